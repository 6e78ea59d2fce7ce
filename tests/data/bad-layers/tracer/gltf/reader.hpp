// The loader including the kernel beside it
#include "tracer/kernel/bsdf.h"
