// The processor including the heat maps above it, in the angled form
#include <sampler/images/heat_maps.h>
