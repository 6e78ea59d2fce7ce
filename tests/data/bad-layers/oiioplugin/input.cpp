// The plugin including the tracer
#include "tracer/tracer.h"
