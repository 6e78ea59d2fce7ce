// The study's pictures: crops in the manner of the paper's figure 7 (c-f), and the
// sample-count maps of the criteria against the oracle's.
#pragma once

#include "sampler/core/expected.h"
#include "tests/bench/quality/study.h"

#include <string>

namespace pixent::study {

// `dir`/<scene>-crops.png: the region of the most critical pixels and, away from it, the
// region where the oracle sends most rays (rows), each as
// uniform 32 | default | best | oracle | reference (columns), enlarged `zoom` times.
Status write_crops(const std::string& path, const SceneStudy& study, int zoom);
// `dir`/<scene>-spp.png: the reference | where the default criterion, the best one and
// the oracle put the rays (blue to red, one scale for the three), scaled to `height`.
Status write_spp_maps(const std::string& path, const SceneStudy& study, int height);

} // namespace pixent::study
