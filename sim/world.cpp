#include "sim/world.hpp"
// Placeholder translation unit: the geometry functions are being written (see git history).
