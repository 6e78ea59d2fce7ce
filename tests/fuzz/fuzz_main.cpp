// A libFuzzer target: PIXENT_FUZZ_ENTRY names the entry point of fuzz_entry.h.
#include "tests/fuzz/fuzz_entry.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    pixent::fuzz::PIXENT_FUZZ_ENTRY(data, size);
    return 0;
}
