#include "../contrastive/contrastive_evaluator.h"
#include "interact2ar/plugin_abi.h"

INTERACT2AR_PLUGIN_LIBRARY(registrar) {
  registrar.add(interact2ar::plugins::contrastive_evaluator_spec(
      "evaluator.rotations", interact2ar::plugins::EvaluatorInput::kRotations,
      "contrastive text-motion evaluator on the representation: root translation and 6D rotations (the dataset's original evaluator)"));
}
