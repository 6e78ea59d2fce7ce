// pixent: the image module's entry (images_module.h).
#include "sampler/images/images_module.h"

#include "sampler/images/heat_maps.h"

extern "C" __attribute__((visibility("default"))) const pixent::ImagesModule*
pixent_images_module() {
    static const pixent::ImagesModule module{&pixent::map_stats, &pixent::write_png_maps};
    return &module;
}
