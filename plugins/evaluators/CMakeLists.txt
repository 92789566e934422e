# The evaluators share one network (contrastive/), compiled once into a static library with a
# precompiled <torch/torch.h>; each plugin library is its registration file linked against it.
add_library(interact2ar_contrastive_evaluators STATIC contrastive/contrastive_evaluator.cc)
set_target_properties(interact2ar_contrastive_evaluators PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_link_libraries(interact2ar_contrastive_evaluators PUBLIC interact2ar::core interact2ar::text)
# The denoisers' <torch/torch.h> PCH: a copy of it costs ~570 MB of disk and a minute to compile.
target_precompile_headers(interact2ar_contrastive_evaluators REUSE_FROM interact2ar_cooperative_denoisers)
interact2ar_project_warnings(interact2ar_contrastive_evaluators)

foreach(variant positions_full positions_body positions_hands rotations)
  interact2ar_add_plugin(interact2ar_evaluator_${variant} SOURCES ${variant}/register.cc LIBRARIES interact2ar_contrastive_evaluators)
  add_dependencies(interact2ar_plugins interact2ar_evaluator_${variant})
endforeach()
