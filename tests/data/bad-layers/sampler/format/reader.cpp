// A format that reaches into the tracer, beside one it may use
#include "sampler/core/expected.h"
#include "tracer/scene.h"
