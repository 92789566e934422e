# Compiler settings shared by every target of the project.

# ccache, when present; paths are hashed relative to the source tree so a fresh clone elsewhere
# (CI) reuses the cache. PCH-compiled translation units are cacheable only with these
# sloppiness settings (the PCH is force-included and its timestamp changes on every rebuild).
find_program(INTERACT2AR_CCACHE ccache)
if(INTERACT2AR_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER
      ${CMAKE_COMMAND} -E env "CCACHE_SLOPPINESS=pch_defines,time_macros,include_file_mtime,include_file_ctime"
      "CCACHE_BASEDIR=${PROJECT_SOURCE_DIR}" CCACHE_NOHASHDIR=1
      ${INTERACT2AR_CCACHE})
endif()

# interact2ar_project_warnings(<target>): -Wall -Wextra for the project's own sources.
function(interact2ar_project_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wno-unused-parameter)
  if(INTERACT2AR_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# INTERACT2AR_SANITIZE: "address" (ASan + UBSan, the default sanitizer build) or "thread"
# (TSan), applied to every target of the project (scripts/sanitize.sh). Third-party libraries
# (libtorch, TBB, OpenMP) stay uninstrumented; docs/reliability.md lists what that hides.
# INTERACT2AR_FUZZ: clang's libFuzzer targets under tests/fuzz (scripts/fuzz.sh); their code is
# built with coverage instrumentation, and with ASan + UBSan so that a fuzzer sees memory errors.
set(INTERACT2AR_SANITIZE "" CACHE STRING "Sanitizer build: address (ASan+UBSan), thread (TSan) or empty")
set_property(CACHE INTERACT2AR_SANITIZE PROPERTY STRINGS "" address thread)
option(INTERACT2AR_FUZZ "Build the libFuzzer targets (clang only)" OFF)
set(INTERACT2AR_SANITIZER_FLAGS "")
if(INTERACT2AR_SANITIZE STREQUAL "address")
  list(APPEND INTERACT2AR_SANITIZER_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=undefined)
elseif(INTERACT2AR_SANITIZE STREQUAL "thread")
  list(APPEND INTERACT2AR_SANITIZER_FLAGS -fsanitize=thread)
elseif(NOT INTERACT2AR_SANITIZE STREQUAL "")
  message(FATAL_ERROR "INTERACT2AR_SANITIZE must be address, thread or empty, got '${INTERACT2AR_SANITIZE}'")
endif()
if(INTERACT2AR_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "INTERACT2AR_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
  endif()
  if(INTERACT2AR_SANITIZE STREQUAL "")
    list(APPEND INTERACT2AR_SANITIZER_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=undefined)
  endif()
  list(APPEND INTERACT2AR_SANITIZER_FLAGS -fsanitize=fuzzer-no-link)
endif()
if(INTERACT2AR_SANITIZER_FLAGS)
  add_compile_options(${INTERACT2AR_SANITIZER_FLAGS} -fno-omit-frame-pointer -g)
  # fuzzer-no-link instruments only; it has no runtime to link (the fuzz targets add -fsanitize=fuzzer).
  list(REMOVE_ITEM INTERACT2AR_SANITIZER_FLAGS -fsanitize=fuzzer-no-link)
  # clang links a static sanitizer runtime into executables only, which leaves the shared
  # libraries' (-Wl,--no-undefined) and the plugins' sanitizer symbols unresolved: ASan's is
  # shared instead. The shared runtime lives in clang's own folder, which the loader does not
  # search: each binary carries it in its run path. TSan's shared runtime cannot be: it must
  # start before libstdc++'s static constructors (their __cxa_atexit reaches an interceptor not
  # yet set up, and crashes), so TSan keeps the executable's static runtime, which exports its
  # symbols to the libraries and plugins, and the libraries drop --no-undefined.
  if(CMAKE_CXX_COMPILER_ID MATCHES "Clang" AND NOT INTERACT2AR_SANITIZE STREQUAL "thread")
    list(APPEND INTERACT2AR_SANITIZER_FLAGS -shared-libsan)
    execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-runtime-dir
                    OUTPUT_VARIABLE INTERACT2AR_SANITIZER_RUNTIME_DIR OUTPUT_STRIP_TRAILING_WHITESPACE)
    list(APPEND INTERACT2AR_SANITIZER_FLAGS "-Wl,-rpath,${INTERACT2AR_SANITIZER_RUNTIME_DIR}")
  endif()
  add_link_options(${INTERACT2AR_SANITIZER_FLAGS})
endif()
