#include "foot_contact_ceres.h"
#include "interact2ar/plugin_abi.h"
#include "interact2ar/plugin_registry.h"

INTERACT2AR_PLUGIN_LIBRARY(registrar) {
  registrar.add(interact2ar::make_plugin<interact2ar::plugins::FootContactCeres>(
      "postprocess.foot_contact_ceres",
      "removes foot skating and floor penetration: Ceres over root translation and leg rotations, upper body untouched"));
}
