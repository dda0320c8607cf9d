raygate_library(raygate_eval DEPS raygate_base raygate_train raygate_generator raygate_oracle Ceres::ceres
                opencv_core opencv_imgproc PkgConfig::DEFLATE ${CMAKE_DL_LIBS})
# Where the MP4 plugin (mp4/) lies in the build tree: the test executables are not beside it.
set_source_files_properties(mp4_plugin.cpp PROPERTIES COMPILE_DEFINITIONS "RAYGATE_MP4_PLUGIN=\"$<TARGET_FILE:raygate_mp4>\"")
add_dependencies(raygate_eval raygate_mp4)
