#include "sampler/images/images_loader.h"

#include <dlfcn.h>

#include <filesystem>
#include <system_error>
#include <vector>

namespace fs = std::filesystem;

namespace pixent {

Expected<std::string> images_module_path() {
    std::error_code ec;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    if (ec)
        return Error{"/proc/self/exe: " + ec.message() + " (the program's folder)"};
    // Installed: bin/../LIBDIR/pixent; built: bin/../lib/pixent.
    const std::vector<fs::path> candidates{
        exe.parent_path() / ".." / PIXENT_MODULE_DIR / kImagesModuleFile,
        exe.parent_path() / ".." / "lib" / "pixent" / kImagesModuleFile};
    for (const fs::path& candidate : candidates)
        if (fs::exists(candidate, ec))
            return candidate.lexically_normal().string();
    return Error{candidates.front().lexically_normal().string() +
                 ": no such file (pixent's image module)"};
}

namespace {

Expected<const ImagesModule*> load() {
    auto path = images_module_path();
    if (!path)
        return Error{path.error()};
    void* handle = ::dlopen(path->c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!handle)
        return Error{*path + ": cannot be loaded: " + ::dlerror()};
    using Entry = const ImagesModule* (*)();
    auto entry = reinterpret_cast<Entry>(::dlsym(handle, kImagesModuleEntry));
    if (!entry)
        return Error{*path + ": no " + kImagesModuleEntry};
    return entry();
}

cli::ImagesLoader& process_loader() {
    static cli::ImagesLoader loader;
    return loader;
}

std::once_flag started;

} // namespace

void cli::ImagesLoader::start() {
    if (!m_module.valid())
        m_module = std::async(std::launch::async, load).share();
}

Expected<const ImagesModule*> cli::ImagesLoader::get() {
    start();
    return m_module.get();
}

void start_images_module() {
    std::call_once(started, [] { process_loader().start(); });
}

Expected<const ImagesModule*> images_module() {
    start_images_module();
    return process_loader().get();
}

} // namespace pixent
