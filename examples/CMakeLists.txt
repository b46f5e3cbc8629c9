# Host tools and examples. Unlike core/, these may allocate, throw and use the
# filesystem (through sharp_platform and the C++ standard library).

# sharp_blob_info: validates a weight blob and prints its summary (the demo's last step).
add_executable(sharp_blob_info sharp_blob_info.cpp)
target_link_libraries(sharp_blob_info PRIVATE sharp::sharp sharp::platform)
target_compile_options(sharp_blob_info PRIVATE -Wall -Wextra)
