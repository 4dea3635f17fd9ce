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

# vmap_add_test(NAME [LABELS unit|closed-loop|slow] SOURCES... LIBS...): a GoogleTest executable
# registered with CTest, its tests labelled (default unit). unit: seconds, no simulator closed
# loop (what `cmake --build build --target quick` runs); closed-loop: runs the simulator's closed
# loop or renders teach runs; slow: anything else that takes more than ~20 s.
set(VMAP_TEST_LABELS unit closed-loop slow)
function(vmap_add_test name)
  if(NOT VMAP_BUILD_TESTS)
    return()
  endif()
  cmake_parse_arguments(T "" "LABELS" "SOURCES;LIBS" ${ARGN})
  if(NOT T_LABELS)
    set(T_LABELS unit)
  endif()
  if(NOT T_LABELS IN_LIST VMAP_TEST_LABELS)
    message(FATAL_ERROR "vmap_add_test(${name}): LABELS must be one of ${VMAP_TEST_LABELS}")
  endif()
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main vmap_warnings)
  target_compile_definitions(${name} PRIVATE
    VMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    VMAP_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 LABELS ${T_LABELS})
  set_property(GLOBAL APPEND PROPERTY VMAP_TESTS_${T_LABELS} ${name})
endfunction()

add_subdirectory(libmap)
add_subdirectory(mapctl)
add_subdirectory(navd)
if(VMAP_BUILD_TESTS)
  add_subdirectory(tests)
  # quick: builds the unit tests only and runs them (ctest -L unit), a couple of minutes at most.
  get_property(vmap_unit_tests GLOBAL PROPERTY VMAP_TESTS_unit)
  cmake_host_system_information(RESULT vmap_cores QUERY NUMBER_OF_LOGICAL_CORES)
  add_custom_target(quick
    COMMAND ${CMAKE_CTEST_COMMAND} --output-on-failure -L "^unit$" -j ${vmap_cores} --timeout 300
    WORKING_DIRECTORY ${PROJECT_BINARY_DIR}
    USES_TERMINAL VERBATIM
    COMMENT "Running the unit tests (ctest -L unit)")
  add_dependencies(quick ${vmap_unit_tests})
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
