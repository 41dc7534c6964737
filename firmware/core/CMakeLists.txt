# The portable firmware core: header-only, templated on the scalar type, no heap, no exceptions, no RTTI.
# The board images, the host's firmware tests and the host simulator all use these same headers.
add_library(hapticsim_core INTERFACE)
target_include_directories(hapticsim_core INTERFACE ${PROJECT_SOURCE_DIR}/firmware)
target_compile_features(hapticsim_core INTERFACE cxx_std_20)
