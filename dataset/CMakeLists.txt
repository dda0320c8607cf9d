raygate_library(raygate_dataset DEPS raygate_base hdf5::hdf5 PkgConfig::DEFLATE nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX)
