// The tracer including a private header of the processor
#include "sampler/vector_log2.h"
