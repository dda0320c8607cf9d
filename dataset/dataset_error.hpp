#pragma once
// The one error type of the dataset library: a clear, one-line message that names the file
// and the problem (never an HDF5 error stack).
#include <stdexcept>
#include <string>

namespace raygate::dataset {

class DatasetError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace raygate::dataset
