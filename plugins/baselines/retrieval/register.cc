#include "interact2ar/plugin_abi.h"
#include "interact2ar/plugin_registry.h"
#include "retrieval_baseline.h"

INTERACT2AR_PLUGIN_LIBRARY(registrar) {
  registrar.add(interact2ar::make_plugin<interact2ar::plugins::RetrievalBaseline>(
      "baseline.retrieval", "the training sequence whose description shares the most words with the prompt, cropped; continues by cut and align"));
}
