// pixent: the criterion that shares a pass's extra rays out (docs/file-formats.md
// section 5): one map of section 4, or a weighted sum of maps, each term divided by its
// mean over the image so that maps of different scales mix by their weights.
#pragma once

#include "sampler/core/expected.h"

#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace pixent {

struct Criterion {
    struct Term {
        int channel = -1; // a MapChannel
        double weight = 1;
    };
    std::vector<Term> terms; // none: no criterion
    // rss(...): the terms added in quadrature, √(Σ_t w_t m_t² / mean(m_t²)), Neyman
    // allocation for a weighted sum of the errors whose σ the maps are
    bool quadrature = false;

    static Criterion of(int channel) { return {{{channel, 1}}}; }
    bool empty() const { return terms.empty(); }
    // "sigma3" for one map; "0.75*sigma3+0.25*blend" for a sum, its weights adding to 1;
    // "rss(0.5*sigma3+0.5*dispsigma3)" in quadrature.
    std::string name() const;
};

// The criterion when none is given: the quality study's choice (docs/quality.md), σ̂
// pooled over 3×3 pixels, weighted for HDR error, relative error and the displayed
// picture. pixent-render --paper runs the paper's `blend`.
inline constexpr std::string_view kDefaultCriterion =
    "0.1*sigma3+0.3*relsigma3+0.6*dispsigma3";
// kDefaultCriterion, parsed.
const Criterion& default_criterion();

// "MAP", or a sum of "W*MAP" and "MAP" terms (a term without a weight weighs 1), e.g.
// "sigma3+blend" or "0.75*sigma3+0.25*CB"; the weights are scaled to add up to 1. The
// error names `option` and the term: an unknown map, a weight that is not a positive
// number, a map given twice. "rss(SUM)" adds SUM's terms in quadrature.
Expected<Criterion> parse_criterion(std::string_view option, std::string_view text);

// The criterion's map from its terms' maps (one per term, one value per pixel): the
// map itself for one term; else Σ_t w_t m_t / mean(m_t), or in quadrature
// √(Σ_t w_t m_t² / mean(m_t²)), a term whose mean is 0 left out (docs/file-formats.md
// section 5).
std::vector<float> criterion_map(const Criterion& criterion,
                                 std::vector<std::vector<float>> term_maps);

} // namespace pixent
