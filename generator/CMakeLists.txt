raygate_library(raygate_generator DEPS raygate_base raygate_data raygate_dataset nlohmann_json::nlohmann_json
                opencv_core opencv_imgproc opencv_imgcodecs OpenMP::OpenMP_CXX)
