// Allowed: the format, the public processor, the tracer, system headers
#include "sampler/format/deep_schema.h"
#include "sampler/maps.h"
#include "tracer/camera.h"
#include <vector>
