file(GLOB app_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(raygate ${app_sources})
target_link_libraries(raygate PRIVATE raygate_bench raygate_eval raygate_train raygate_oracle
                      raygate_generator raygate_dataset raygate_base CLI11::CLI11)
# One translation unit for all command files: each includes CLI11 (header-only), which cost
# about 16 s to compile per file at -O3; together they compile in 66 s instead of 411 s of CPU
# (docs/notes/2026-12-21-ci-compile-time.md).
set_target_properties(raygate PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}
                      UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 0)
# Instrumented, -O0 compiles the commands in half of -O1's time; their work runs in the
# libraries, which keep -O1.
if(RAYGATE_SANITIZE)
  target_compile_options(raygate PRIVATE -O0)
endif()
