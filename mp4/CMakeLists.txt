# The MP4 plugin, loaded by eval/mp4_plugin.cpp only when a video is written. It lies beside
# the binary (and is copied beside the Python extension); eval also knows its place in the
# build tree, for the test executables.
add_library(raygate_mp4 MODULE mp4_writer.cpp)
target_include_directories(raygate_mp4 PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(raygate_mp4 PRIVATE opencv_core opencv_videoio)
set_target_properties(raygate_mp4 PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
