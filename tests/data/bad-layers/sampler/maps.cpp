// The processor including a program
#include "sampler/cmd/options.h"
