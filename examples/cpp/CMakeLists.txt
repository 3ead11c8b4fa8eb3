# A program outside tdm that loads a trained run and acts with its policy, through the
# installed package (Debian: tdm-dev): cmake -S examples/cpp -B build-example && cmake --build build-example
cmake_minimum_required(VERSION 3.25)
project(tdm_act_example LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(tdm 0.13 REQUIRED)
add_executable(act act.cc)
target_link_libraries(act PRIVATE tdm::tdm_run)
