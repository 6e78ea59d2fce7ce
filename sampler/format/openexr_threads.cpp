#include "sampler/format/openexr_threads.h"

#include <OpenEXR/ImfThreading.h>

namespace pixent {

void openexr_on_calling_threads() {
    Imf::setGlobalThreadCount(0);
}

} // namespace pixent
