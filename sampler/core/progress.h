// pixent: the progress callback of the long library calls (a pass, the maps).
#pragma once

#include <functional>

namespace pixent {

// Fraction of the work done, from 0 to 1; each call says on which thread it is called.
using Progress = std::function<void(double fraction)>;

} // namespace pixent
