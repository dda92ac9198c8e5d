// Expansion of components (`.comp`, `.init`, `.override`) into plain declarations and clauses.
#pragma once

#include "reasoner/ast.h"
#include "reasoner/diagnostics.h"

namespace restock::reasoner {

/// Replaces the program's components and instances by what they declare and derive, with
/// qualified names (`instance.relation`); errors (undefined component, wrong argument count,
/// recursive instantiation) go to `diag`. Returns false on error. A program without components is
/// left as it is.
bool expand_components(ast::Program& program, Diagnostics& diag);

}  // namespace restock::reasoner
