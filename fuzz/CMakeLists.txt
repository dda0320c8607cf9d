# libFuzzer targets for the readers of untrusted input: a shard file, the environment
# config JSON (--config), the experiment preset JSON (raygate table --config) and the
# training config stored in checkpoints (--resume). A project of its own, built with clang
# so that the raygate libraries it links are instrumented too (coverage + ASan + UBSan):
#   CC=clang CXX=clang++ cmake -S fuzz -B build-fuzz && cmake --build build-fuzz --target fuzz_targets
# scripts/fuzz.sh does that, seeds the corpora and runs each target for a bounded time.
cmake_minimum_required(VERSION 3.20)
project(raygate_fuzz LANGUAGES C CXX)

if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "libFuzzer needs clang: configure with CC=clang CXX=clang++")
endif()
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
set(RAYGATE_BUILD_TESTS OFF CACHE BOOL "" FORCE)
set(CMAKE_CXX_STANDARD 17)  # the raygate project sets it in its own scope, below this one
set(CMAKE_CXX_STANDARD_REQUIRED ON)

# Everything below, the raygate libraries included, gets coverage instrumentation and the
# sanitizers; only the fuzz executables link libFuzzer's main.
add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -g)
add_link_options(-fsanitize=address,undefined)
add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/.. raygate EXCLUDE_FROM_ALL)

function(raygate_fuzzer name)
  cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARG_LIBS})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  add_dependencies(fuzz_targets ${name})
endfunction()

add_custom_target(fuzz_targets)
raygate_fuzzer(fuzz_shard_reader LIBS raygate_dataset)
raygate_fuzzer(fuzz_env_config LIBS raygate_generator)
raygate_fuzzer(fuzz_experiment_config LIBS raygate_eval)
raygate_fuzzer(fuzz_train_config LIBS raygate_train)

# Writes small valid shards as the reader's seed corpus (no libFuzzer main).
add_executable(make_shard_seeds make_shard_seeds.cpp)
target_link_libraries(make_shard_seeds PRIVATE raygate_dataset)
add_dependencies(fuzz_targets make_shard_seeds)
