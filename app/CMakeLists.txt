file(GLOB app_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(raygate ${app_sources})
target_link_libraries(raygate PRIVATE raygate_bench raygate_eval raygate_train raygate_oracle
                      raygate_generator raygate_dataset raygate_base CLI11::CLI11)
set_target_properties(raygate PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
