# One GoogleTest executable per *_test.cpp; CTest runs each test case on its own.
find_package(GTest REQUIRED)
include(GoogleTest)
file(GLOB test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(src ${test_sources})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE raygate_bench raygate_eval raygate_train raygate_oracle
                        raygate_generator raygate_dataset raygate_base GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE RAYGATE_BINARY="$<TARGET_FILE:raygate>"
                             RAYGATE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(${name} raygate)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endforeach()
