cmake_minimum_required(VERSION 3.22)
project(vmap VERSION 0.1.0 LANGUAGES CXX)

# vmap: visual memory and visual-servoing navigation for a wheeled robot with one camera.
# One CMake target per module of libmap; mapctl and navd are thin executables over it.

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(VMAP_WERROR "Treat compiler warnings as errors" OFF)
set(VMAP_SANITIZE "" CACHE STRING "Sanitizers to build with, e.g. address or address,undefined")
option(VMAP_BUILD_TESTS "Build the tests" ON)
option(VMAP_BUILD_BENCHMARKS "Build the benchmarks" ON)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

find_package(SQLite3 REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)

# Warnings and sanitizers for our own targets only.
add_library(vmap_warnings INTERFACE)
target_compile_options(vmap_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow=local
                                               -Wnon-virtual-dtor)
if(VMAP_WERROR)
  target_compile_options(vmap_warnings INTERFACE -Werror)
endif()
if(VMAP_SANITIZE)
  add_compile_options(-fsanitize=${VMAP_SANITIZE} -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${VMAP_SANITIZE})
endif()
install(TARGETS vmap_warnings EXPORT vmapTargets)

if(VMAP_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()
if(VMAP_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

# vmap_add_test(NAME SOURCES... LIBS...): a GoogleTest executable registered with CTest.
function(vmap_add_test name)
  if(NOT VMAP_BUILD_TESTS)
    return()
  endif()
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main vmap_warnings)
  target_compile_definitions(${name} PRIVATE
    VMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    VMAP_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

add_subdirectory(libmap)
add_subdirectory(mapctl)
add_subdirectory(navd)
if(VMAP_BUILD_TESTS)
  add_subdirectory(tests)
endif()

# libmap as an installable CMake package: find_package(vmap) gives vmap::map.
install(EXPORT vmapTargets NAMESPACE vmap:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/vmap)
configure_package_config_file(cmake/vmapConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/vmapConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/vmap)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/vmapConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/vmapConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/vmapConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/vmap)
