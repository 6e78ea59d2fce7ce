// pixent: loads the image module (sampler/images/images_module.h) on a thread of its own.
#pragma once

#include "sampler/core/expected.h"
#include "sampler/images/images_module.h"

#include <future>
#include <string>

namespace pixent {

namespace cli {

// start() begins loading lib/pixent/pixent_images.so, found beside the program's bin/
// folder as installed or built; get() waits for it. The module stays loaded.
class ImagesLoader {
public:
    void start();
    // Starts the load if start() was not called, and waits for it.
    Expected<const ImagesModule*> get();

private:
    std::shared_future<Expected<const ImagesModule*>> m_module;
};

} // namespace cli

// The module's file, found as ImagesLoader finds it, without loading it; the message
// names the file where it is missing.
Expected<std::string> images_module_path();

// The process's one load of the module, for the tracer's pictures and textures and the
// workflow's PNG files: start_images_module() begins it on a thread of its own, and
// images_module() starts it if need be and waits for it.
void start_images_module();
Expected<const ImagesModule*> images_module();

} // namespace pixent
