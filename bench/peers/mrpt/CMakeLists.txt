# radhar-mrpt-peer: times MRPT's lookup-table collision query (CPTG_DiffDrive_C) on
# radhar's benchmark scenes.  Needs Debian's libmrpt-nav-dev (MRPT >= 2.0).
#
#   cmake -S bench/peers/mrpt -B .cache/mrpt-peer/build -DCMAKE_BUILD_TYPE=Release
#   cmake --build .cache/mrpt-peer/build -j1
cmake_minimum_required(VERSION 3.16)
project(radhar_mrpt_peer LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
# Release at -O2 (CMake's default Release flags are -O3 -DNDEBUG).
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG")

find_package(mrpt-nav REQUIRED)

add_executable(radhar-mrpt-peer mrpt_peer.cpp)
target_link_libraries(radhar-mrpt-peer PRIVATE mrpt::nav)
target_compile_options(radhar-mrpt-peer PRIVATE -Wall -Wextra)
