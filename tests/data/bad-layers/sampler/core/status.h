// A foundation that reaches into the processor
#include "sampler/maps.h"
