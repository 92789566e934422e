# interact2ar_add_plugin(<target> SOURCES <files...> [LIBRARIES <libs...>] [OUTPUT_DIR <dir>])
#
# Builds one plugin library: a MODULE (dlopen-only) library linked against the core library
# (libinteract2ar_core: the plugin ABI surface) and LIBRARIES (another framework library such as
# interact2ar::data or interact2ar::text where the plugin needs one), with hidden symbols,
# written to the build's plugin folder where `interact2ar` discovers it. The
# library must contain exactly one INTERACT2AR_PLUGIN_LIBRARY(...) block (see
# framework/include/interact2ar/plugin_abi.h).
function(interact2ar_add_plugin target)
  cmake_parse_arguments(ARG "" "OUTPUT_DIR" "SOURCES;LIBRARIES" ${ARGN})
  if(NOT ARG_SOURCES)
    message(FATAL_ERROR "interact2ar_add_plugin(${target}): SOURCES is required")
  endif()
  if(NOT ARG_OUTPUT_DIR)
    set(ARG_OUTPUT_DIR ${INTERACT2AR_PLUGIN_OUTPUT_DIR})
  endif()
  add_library(${target} MODULE ${ARG_SOURCES})
  target_link_libraries(${target} PRIVATE interact2ar::core ${ARG_LIBRARIES})
  set_target_properties(${target} PROPERTIES
    PREFIX ""
    LIBRARY_OUTPUT_DIRECTORY ${ARG_OUTPUT_DIR})
  interact2ar_project_warnings(${target})
endfunction()
