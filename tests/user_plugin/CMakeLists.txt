# A user's own memory strategy, built the way the README's "write your own memory strategy"
# section says, into a folder of its own: the framework is never told about it; the CLI finds it
# through --plugin-dir only.
set(INTERACT2AR_USER_PLUGIN_DIR ${CMAKE_BINARY_DIR}/tests/user_plugins PARENT_SCOPE)
add_custom_target(interact2ar_user_plugins)
interact2ar_add_plugin(interact2ar_memory_doubling
  SOURCES doubling_memory.cc
  OUTPUT_DIR ${CMAKE_BINARY_DIR}/tests/user_plugins)
add_dependencies(interact2ar_user_plugins interact2ar_memory_doubling)
