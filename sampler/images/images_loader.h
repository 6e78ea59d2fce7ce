// pixent: loads the image module (sampler/images/images_module.h) on a thread of its own.
#pragma once

#include "sampler/core/expected.h"
#include "sampler/images/images_module.h"

#include <future>

namespace pixent::cli {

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

} // namespace pixent::cli
