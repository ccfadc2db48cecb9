cmake_minimum_required(VERSION 3.18)
project(s3o VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(S3O_BUILD_TESTS "Build the GoogleTest unit tests" ON)
option(S3O_BUILD_PYTHON "Build the pybind11 module" ON)

if(S3O_BUILD_TESTS)
  enable_testing()
endif()
add_subdirectory(native)
