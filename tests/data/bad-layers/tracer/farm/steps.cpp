// The farm including a program
#include "tracer/cmd/options.h"
