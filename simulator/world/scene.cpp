// The simulated world (filled in as the simulator grows).
#include "simulator/world/scene.h"
