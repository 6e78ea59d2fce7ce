#include "sampler/images/images_loader.h"

#include <dlfcn.h>

#include <filesystem>
#include <system_error>
#include <vector>

namespace fs = std::filesystem;

namespace pixent::cli {

namespace {

Expected<const ImagesModule*> load() {
    std::error_code ec;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    if (ec)
        return Error{"/proc/self/exe: " + ec.message() + " (the program's folder)"};
    // Installed: bin/../LIBDIR/pixent; built: bin/../lib/pixent.
    std::vector<fs::path> candidates{
        exe.parent_path() / ".." / PIXENT_MODULE_DIR / kImagesModuleFile,
        exe.parent_path() / ".." / "lib" / "pixent" / kImagesModuleFile};
    const fs::path* found = nullptr;
    for (const fs::path& candidate : candidates)
        if (fs::exists(candidate, ec)) {
            found = &candidate;
            break;
        }
    if (!found)
        return Error{candidates.front().lexically_normal().string() +
                     ": no such file (pixent's image module)"};
    const std::string path = found->lexically_normal().string();
    void* handle = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!handle)
        return Error{path + ": cannot be loaded: " + ::dlerror()};
    using Entry = const ImagesModule* (*)();
    auto entry = reinterpret_cast<Entry>(::dlsym(handle, kImagesModuleEntry));
    if (!entry)
        return Error{path + ": no " + kImagesModuleEntry};
    return entry();
}

} // namespace

void ImagesLoader::start() {
    if (!m_module.valid())
        m_module = std::async(std::launch::async, load).share();
}

Expected<const ImagesModule*> ImagesLoader::get() {
    start();
    return m_module.get();
}

} // namespace pixent::cli
