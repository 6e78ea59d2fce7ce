// Where OpenEXR compresses and decompresses: on the threads that read and write.
#pragma once

namespace pixent {

// Sets OpenEXR's thread pool to no threads. Every file is then compressed and
// decompressed on the thread that reads or writes it: the deep file's rows on the
// render's in-order sink, a TBB worker, while the other workers trace
// (docs/file-formats.md section 1). OpenImageIO resets the pool whenever it opens an
// EXR file, from its "exr_threads" attribute, which the images module sets to match
// when it loads (images_module.cpp).
void openexr_on_calling_threads();

} // namespace pixent
