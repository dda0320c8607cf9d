# Benchmark routines behind `raygate bench ...`; the PyTorch reference and scripts sit beside.
raygate_library(raygate_bench DEPS raygate_eval raygate_train raygate_oracle raygate_generator raygate_dataset)

