# A project outside tdm that uses its installed CMake package (tests/integration/install_test.sh).
cmake_minimum_required(VERSION 3.25)
project(tdm_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(tdm 0.13 REQUIRED)
add_executable(consumer consumer.cc)
target_link_libraries(consumer PRIVATE tdm::tdm_wire tdm::tdm_planner)
