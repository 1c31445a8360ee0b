# A GPU project's test suite using hairref in-process (docs/oracle.md): find_package,
# run one stage on its own inputs, diff against its own result.
cmake_minimum_required(VERSION 3.20)
project(hairref_consumer CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(hairref CONFIG REQUIRED)
add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE hairref::hairref)
