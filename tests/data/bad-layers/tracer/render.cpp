// Allowed: the format, the public processor (also by a relative path), the tracer,
// system headers
#include "../sampler/criterion.h"
#include "sampler/format/deep_schema.h"
#include "sampler/maps.h"
#include "tracer/camera.h"
#include <vector>
