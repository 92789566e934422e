# Deliberately broken plugin libraries, one per failure the host must survive. Each is built from
# bad_plugin.cc with one BAD_* variant defined, into a folder of its own (never the real plugin
# folder), and loaded by plugin_registry_tests and cli_tests.
set(INTERACT2AR_BAD_PLUGIN_DIR ${CMAKE_BINARY_DIR}/tests/bad_plugins PARENT_SCOPE)
set(dir ${CMAKE_BINARY_DIR}/tests/bad_plugins)
add_custom_target(interact2ar_bad_plugins)
foreach(variant
    not_a_plugin wrong_magic abi_version cxx11_abi torch_version json_version
    no_register registration_throws registers_nothing duplicate_real duplicate_within
    factory_throws wrong_kind_prefix)
  string(TOUPPER ${variant} upper)
  interact2ar_add_plugin(bad_${variant} SOURCES bad_plugin.cc OUTPUT_DIR ${dir})
  target_compile_definitions(bad_${variant} PRIVATE BAD_${upper}=1)
  add_dependencies(interact2ar_bad_plugins bad_${variant})
endforeach()
# Not a library at all: a text file with a .so name.
file(WRITE ${dir}/garbage.so "this is not an ELF file\n")
