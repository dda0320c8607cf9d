raygate_library(raygate_eval DEPS raygate_base raygate_train raygate_generator raygate_oracle Ceres::ceres
                opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio)
