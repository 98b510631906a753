# A project that uses an installed r2r package (scripts/test.sh installs r2r and builds this).
cmake_minimum_required(VERSION 3.22)
project(r2r_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(r2r REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE r2r::io)
