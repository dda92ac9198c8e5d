// A lower bound on the makespan of restock's clean restocking domain (domains/restock.pddl), from
// what no schedule avoids: every product is picked where it is, carried along the shortest route
// to its table and placed there, by one robot that holds one product at a time and must then go
// back to where the next product waits. It is far stronger than the temporal relaxation's critical
// path on a delivery (that path is one product's trip), and it is what tells how good a plan for
// 1,000 products is.
#pragma once

#include "planner/pddl/ast.h"

namespace restock::planner {

/// The bound for a problem of the clean domain whose goal is a conjunction of (on ?p ?t); 0 when
/// the problem is of another shape (its makespan is then bounded by the search's own relaxation).
double store_makespan_bound(const pddl::Problem& problem);

}  // namespace restock::planner
