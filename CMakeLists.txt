cmake_minimum_required(VERSION 3.18)
project(interact2ar VERSION 0.1.0 LANGUAGES CXX)

# Everything compiled here is C++17; warnings are on for the project's own code only
# (third-party headers come in as system headers through their imported targets).
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Symbols are hidden unless a header marks them INTERACT2AR_API: plugins cannot clash with each
# other, and the framework's type information lives in exactly one library.
set(CMAKE_CXX_VISIBILITY_PRESET hidden)
set(CMAKE_VISIBILITY_INLINES_HIDDEN ON)

option(INTERACT2AR_BUILD_TESTS "Build the GoogleTest suite" ON)
option(INTERACT2AR_WERROR "Treat warnings in project code as errors" OFF)

include(cmake/Interact2ArCompiler.cmake)

# Output layout: bin/interact2ar finds its plugins in ../plugins relative to itself.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(INTERACT2AR_PLUGIN_OUTPUT_DIR ${CMAKE_BINARY_DIR}/plugins)
set(CMAKE_BUILD_RPATH ${CMAKE_BINARY_DIR}/lib)

find_package(Torch REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(TBB REQUIRED)
find_package(Boost 1.74 REQUIRED COMPONENTS program_options filesystem)
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)
# tcmalloc for every executable: glibc returns large freed blocks to the OS, so each fresh torch
# tensor of some MB page-faults anew (docs/benchmarks.md). Linked into executables only, first,
# and kept even though no symbol is
# referenced directly.
pkg_check_modules(TCMALLOC REQUIRED libtcmalloc_minimal)
set(INTERACT2AR_MALLOC_LIBS -Wl,--no-as-needed ${TCMALLOC_LINK_LIBRARIES} -Wl,--as-needed)
if(INTERACT2AR_SANITIZER_FLAGS)
  set(INTERACT2AR_MALLOC_LIBS "")  # the sanitizers bring their own allocator
endif()

include(cmake/Interact2ArPlugin.cmake)

add_subdirectory(framework)
add_subdirectory(plugins)

if(INTERACT2AR_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(INTERACT2AR_SANITIZE STREQUAL "thread")
  # The TSan build's own check that it sees races in parallel loops and no false ones (sanitize.sh).
  add_executable(tsan_parallel_check tests/sanitizers/tsan_parallel_check.cc)
  target_include_directories(tsan_parallel_check PRIVATE framework/include)
  target_link_libraries(tsan_parallel_check PRIVATE TBB::tbb)
endif()
if(INTERACT2AR_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
