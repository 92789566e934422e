# The network and method in a static library (precompiled <torch/torch.h>), linked by the
# plugin and by its tests, which reach the token-level pieces the plugin interface does not show.
add_library(interact2ar_intermask STATIC vqvae.cc intermask_baseline.cc)
set_target_properties(interact2ar_intermask PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_link_libraries(interact2ar_intermask PUBLIC interact2ar::core interact2ar_cooperative_denoisers)
# The denoisers' <torch/torch.h> PCH: a copy of it costs ~570 MB of disk and a minute to compile.
target_precompile_headers(interact2ar_intermask REUSE_FROM interact2ar_cooperative_denoisers)
interact2ar_project_warnings(interact2ar_intermask)

interact2ar_add_plugin(interact2ar_baseline_intermask SOURCES register.cc LIBRARIES interact2ar_intermask)
add_dependencies(interact2ar_plugins interact2ar_baseline_intermask)
