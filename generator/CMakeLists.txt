raygate_library(raygate_generator DEPS raygate_base raygate_data raygate_dataset nlohmann_json::nlohmann_json
                opencv_core opencv_imgproc OpenMP::OpenMP_CXX)

# Each vector kernel set is compiled for its own instruction set whatever the build's -march,
# so that every build has all three and picks one at start-up by the CPU
# (generator/render_kernels.cpp). No -mfma: the AVX2 file fuses a * b + c where the plain
# one does, both as the build's own flags allow (AVX-512 brings its own fused multiply-add).
set_source_files_properties(render_kernels_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2")
set_source_files_properties(render_kernels_avx512.cpp PROPERTIES COMPILE_OPTIONS "-mavx512f;-mavx512bw;-mavx512vl")
