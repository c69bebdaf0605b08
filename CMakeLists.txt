cmake_minimum_required(VERSION 3.22)
project(tissueguard VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(TG_WERROR "Treat warnings as errors (on in CI)" OFF)
option(TG_WITH_ROS1 "Build the dVRK backend over ROS1 when ROS1 is found" ON)
set(TG_DISABLE "" CACHE STRING "Parts to leave out of the build (policy cloud sim ros1 ...), for development")
option(TG_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)

# Warnings for the project's own code only (third-party headers are SYSTEM).
add_library(tg_warnings INTERFACE)
target_compile_options(tg_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow=local
                                             -Wno-unused-parameter)
if(TG_WERROR)
  target_compile_options(tg_warnings INTERFACE -Werror)
endif()
if(TG_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  # Under ASan, Eigen stops trusting malloc's 16-byte alignment and over-allocates by hand;
  # the uninstrumented PCL then frees such blocks with plain free() (our non-inlined copy of
  # Eigen's allocator wins at link time): ASan reports a bad free in PCL's RANSAC. glibc's
  # and ASan's malloc both return 16-byte-aligned memory, which is all Eigen needs here.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)

enable_testing()

add_subdirectory(core)
add_subdirectory(hw)
add_subdirectory(render)
add_subdirectory(app)
add_subdirectory(app/train)
add_subdirectory(ui)
add_subdirectory(app/run)
add_subdirectory(app/cli)
add_subdirectory(tests)
add_subdirectory(bench)
add_subdirectory(studies)
