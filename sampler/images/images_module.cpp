// pixent: the image module's entry (images_module.h).
#include "sampler/images/images_module.h"

#include "sampler/images/heat_maps.h"

#include <OpenImageIO/imageio.h>

extern "C" __attribute__((visibility("default"))) const pixent::ImagesModule*
pixent_images_module() {
    // OIIO resets OpenEXR's pool whenever it opens an EXR file: none, as the programs
    // have it (openexr_threads.h)
    OIIO::attribute("exr_threads", -1);
    static const pixent::ImagesModule module{&pixent::map_stats,
                                             &pixent::write_png_maps,
                                             &pixent::write_criterion_png_maps,
                                             &pixent::png_map_groups,
                                             &pixent::write_picture,
                                             &pixent::writes_image,
                                             &pixent::write_flat_png,
                                             &pixent::decode_image};
    return &module;
}
