#include "../contrastive/contrastive_evaluator.h"
#include "interact2ar/plugin_abi.h"

INTERACT2AR_PLUGIN_LIBRARY(registrar) {
  registrar.add(interact2ar::plugins::contrastive_evaluator_spec(
      "evaluator.positions_body", interact2ar::plugins::EvaluatorInput::kPositionsBody,
      "contrastive text-motion evaluator on global positions of the 22 body joints of both people (world frame)"));
}
