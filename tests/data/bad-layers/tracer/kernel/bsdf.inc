// A kernel fragment including the loader beside it, by a relative path
#include "../gltf/loader.h"
