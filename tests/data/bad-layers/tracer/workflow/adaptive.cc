// The workflow including the farm above it
#include "tracer/farm/steps.h"
