# A project of your own using the installed tubempc package (docs/install.md):
#   cmake -S examples/cpp -B build-example -DCMAKE_PREFIX_PATH=<prefix> && cmake --build build-example
cmake_minimum_required(VERSION 3.25)
project(my_controller LANGUAGES CXX)
find_package(tubempc 0.1 REQUIRED)
add_executable(my_controller my_controller.cpp)
target_link_libraries(my_controller PRIVATE tubempc::tubempc)
