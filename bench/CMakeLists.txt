# Benchmark routines behind `raygate bench ...`; the PyTorch reference and scripts sit beside.
raygate_library(raygate_bench DEPS raygate_eval raygate_train raygate_oracle raygate_generator raygate_dataset)

# recurrent_bench: the recurrent network's training cost per sample beside GA's (bench/
# recurrent_bench.hpp; not in `raygate bench` yet). Its main is written into the build tree
# so that the folder's glob keeps it out of raygate_bench.
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/recurrent_bench_main.cpp
     "#include \"bench/recurrent_bench.hpp\"\nint main(int argc, char** argv) { return raygate::bench::recurrent_bench_main(argc, argv); }\n")
add_executable(recurrent_bench ${CMAKE_CURRENT_BINARY_DIR}/recurrent_bench_main.cpp)
target_link_libraries(recurrent_bench PRIVATE raygate_bench)
