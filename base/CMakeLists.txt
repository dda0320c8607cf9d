# What every library uses: one-line error text, the atomic file replace and the MPI job.
# Below all others.
find_package(MPI REQUIRED COMPONENTS C)
raygate_library(raygate_base DEPS MPI::MPI_C)
