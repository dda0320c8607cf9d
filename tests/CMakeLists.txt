# One GoogleTest executable per *_test.cpp; CTest runs each test case on its own.
# The suites that run whole generate/train/dagger/table jobs through the binary (and kill,
# starve or race them) carry the label whole-run: the sanitizer pass leaves them out
# (scripts/sanitize.sh), their code paths being covered there by the smaller suites.
set(whole_run_suites dagger_test mpi_dagger_test mpi_generate_test mpi_table_test mpi_train_test
                     reliability_diskfull_test reliability_kill_test reliability_readers_test table_run_test)
# The suites that read back the images and videos raygate writes, with OpenCV's own codecs
# (raygate itself links neither: eval/png.hpp, eval/mp4_plugin.hpp).
set(image_reading_suites png_test renderer_test table_test video_test)
option(RAYGATE_WHOLE_RUN_TESTS "Build the whole-run suites (scripts/sanitize.sh leaves them out)" ON)
find_package(GTest REQUIRED)
include(GoogleTest)
file(GLOB test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(src ${test_sources})
  get_filename_component(name ${src} NAME_WE)
  if(name IN_LIST whole_run_suites AND NOT RAYGATE_WHOLE_RUN_TESTS)
    continue()
  endif()
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE raygate_bench raygate_eval raygate_train raygate_oracle
                        raygate_generator raygate_dataset raygate_base GTest::gtest GTest::gtest_main)
  if(name IN_LIST image_reading_suites)
    target_link_libraries(${name} PRIVATE opencv_imgcodecs opencv_videoio)
  endif()
  # The suites' own code checks results; the work runs in the libraries, at the build's level.
  # -O1 compiles the suites in 0.64 of -O3's time, -O0 instrumented in about half of -O1's
  # (docs/notes/2026-12-21-ci-compile-time.md).
  target_compile_options(${name} PRIVATE $<IF:$<BOOL:${RAYGATE_SANITIZE}>,-O0,-O1>)
  target_compile_definitions(${name} PRIVATE RAYGATE_BINARY="$<TARGET_FILE:raygate>"
                             RAYGATE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(${name} raygate)
  set(labels unit)
  if(name IN_LIST whole_run_suites)
    set(labels whole-run)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 LABELS ${labels})
endforeach()

# The shard writer that dataset_atomic_test kills: a program of its own, not a test case.
add_executable(dataset_atomic_writer dataset_atomic_writer.cpp)
target_link_libraries(dataset_atomic_writer PRIVATE raygate_dataset GTest::gtest)
target_compile_definitions(dataset_atomic_test PRIVATE
                           RAYGATE_ATOMIC_WRITER="$<TARGET_FILE:dataset_atomic_writer>")
add_dependencies(dataset_atomic_test dataset_atomic_writer)

# The trainer with one rank's weights nudged, that mpi_train_test runs under mpirun.
if(RAYGATE_WHOLE_RUN_TESTS)
  add_executable(mpi_train_driver mpi_train_driver.cpp)
  target_link_libraries(mpi_train_driver PRIVATE raygate_train raygate_base)
  target_compile_definitions(mpi_train_test PRIVATE RAYGATE_TRAIN_DRIVER="$<TARGET_FILE:mpi_train_driver>")
  add_dependencies(mpi_train_test mpi_train_driver)
endif()
