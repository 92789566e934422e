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
