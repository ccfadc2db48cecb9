# The native library: one folder per concept of the method under src/s3o/, each
# with its sources and its *_test.cc beside them (as Ceres does).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio video optflow ximgproc)
find_package(Ceres 2.0 REQUIRED)
find_package(embree 3 REQUIRED)
find_package(OpenMesh REQUIRED)
find_package(CGAL 5 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
find_package(CLI11 REQUIRED)
find_path(XXHASH_INCLUDE_DIR xxhash.h REQUIRED)
find_library(XXHASH_LIBRARY NAMES xxhash REQUIRED)

file(GLOB_RECURSE S3O_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/s3o/*.cc)
file(GLOB_RECURSE S3O_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/s3o/*_test.cc)
list(REMOVE_ITEM S3O_SOURCES ${S3O_TEST_SOURCES})

file(GLOB_RECURSE S3O_HEADERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/s3o/*.h)
# s3o/source_hash.h: a hash of the sources, regenerated whenever one changes.
set(S3O_GENERATED ${CMAKE_CURRENT_BINARY_DIR}/generated)
add_custom_command(
  OUTPUT ${S3O_GENERATED}/s3o/source_hash.h
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_CURRENT_SOURCE_DIR}/src/s3o
          -DOUT=${S3O_GENERATED}/s3o/source_hash.h -P ${CMAKE_CURRENT_SOURCE_DIR}/source_hash.cmake
  DEPENDS ${S3O_SOURCES} ${S3O_HEADERS} ${CMAKE_CURRENT_SOURCE_DIR}/source_hash.cmake
  COMMENT "Hashing the native sources")

add_library(s3o STATIC ${S3O_SOURCES} ${S3O_GENERATED}/s3o/source_hash.h)
target_include_directories(s3o PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src ${XXHASH_INCLUDE_DIR}
                           ${S3O_GENERATED})
target_compile_definitions(s3o PUBLIC S3O_VERSION="${PROJECT_VERSION}" _USE_MATH_DEFINES)
target_compile_options(s3o PRIVATE -Wall -Wextra -Wno-unused-parameter)
target_link_libraries(s3o PUBLIC
  Eigen3::Eigen ${OpenCV_LIBS} Ceres::ceres embree OpenMeshCore OpenMeshTools CGAL::CGAL
  nlohmann_json::nlohmann_json Threads::Threads ${XXHASH_LIBRARY})

add_executable(s3o_cli cli/main.cc)
set_target_properties(s3o_cli PROPERTIES OUTPUT_NAME s3o)
target_link_libraries(s3o_cli PRIVATE s3o CLI11::CLI11)

if(S3O_BUILD_PYTHON)
  find_package(Python 3 REQUIRED COMPONENTS Interpreter Development.Module NumPy)
  find_package(pybind11 2.6 REQUIRED CONFIG)
  pybind11_add_module(s3o_native MODULE python/module.cc)
  target_link_libraries(s3o_native PRIVATE s3o)
  target_compile_definitions(s3o_native PRIVATE
    S3O_PYTHON_VERSION="${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}")
  set_target_properties(s3o_native PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
endif()

if(S3O_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_executable(s3o_tests ${S3O_TEST_SOURCES})
  target_link_libraries(s3o_tests PRIVATE s3o GTest::gtest GTest::gtest_main)
  target_compile_definitions(s3o_tests PRIVATE
    S3O_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data")
  include(GoogleTest)
  gtest_discover_tests(s3o_tests DISCOVERY_TIMEOUT 60)
endif()
