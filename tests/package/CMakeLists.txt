cmake_minimum_required(VERSION 3.22)
project(vmap_package_consumer CXX)
# Built by the test "package_consumer": links the installed vmap::map.
set(CMAKE_CXX_STANDARD 20)
find_package(vmap REQUIRED)
add_executable(c main.cc)
target_link_libraries(c PRIVATE vmap::map)
