// The heat maps including pixent-sample's run above them, by a relative path
#include "../run/sample.h"
