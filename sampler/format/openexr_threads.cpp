#include "sampler/format/openexr_threads.h"

#include <OpenEXR/ImfThreading.h>
#include <OpenImageIO/imageio.h>

namespace pixent {

void openexr_on_calling_threads() {
    OIIO::attribute("exr_threads", -1); // -1: none in OpenEXR (0 would be one per core)
    Imf::setGlobalThreadCount(0);
}

} // namespace pixent
