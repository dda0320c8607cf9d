raygate_library(raygate_train DEPS raygate_base raygate_dataset raygate_generator raygate_oracle Eigen3::Eigen
                hdf5::hdf5 OpenMP::OpenMP_CXX BLAS::BLAS)
