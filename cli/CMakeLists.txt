# ta_cli: the command-line option declarations `atlas` (tools/) and atlasd
# (server/) share, so both expose the same flags from one declaration.
# Its own target because tools and server may not depend on each other, and
# storage is too low a layer for CLI11.
add_library(ta_cli STATIC src/options.cpp src/meshing_options.cpp)
target_include_directories(ta_cli PUBLIC include)
target_link_libraries(ta_cli PUBLIC ta_storage CLI11::CLI11 PRIVATE ta_warnings ta_sanitize)
