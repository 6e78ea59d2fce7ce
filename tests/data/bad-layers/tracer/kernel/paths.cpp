// The kernel including the workflow above it
#include "tracer/workflow/adaptive.h"
