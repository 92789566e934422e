#include "interact2ar/evaluator.h"

namespace interact2ar {

// Out of line, so the vtable and type information live in the core library alone.
Evaluator::~Evaluator() = default;

}  // namespace interact2ar
