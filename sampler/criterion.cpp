#include "sampler/criterion.h"

#include "sampler/core/text.h"
#include "sampler/format/maps_file.h"

#include <charconv>
#include <cmath>
#include <cstdio>

namespace pixent {

std::string Criterion::name() const {
    std::string name;
    if (terms.size() == 1)
        name = map_channel_names()[size_t(terms[0].channel)];
    else
        for (const Term& t : terms) {
            char weight[32];
            std::snprintf(weight, sizeof weight, "%.6g*", t.weight);
            name += (name.empty() ? "" : "+") + std::string(weight) +
                    map_channel_names()[size_t(t.channel)];
        }
    return quadrature ? "rss(" + name + ")" : name;
}

namespace {

Expected<Criterion::Term> parse_term(std::string_view option, std::string_view text) {
    Criterion::Term term;
    std::string_view map = trim(text);
    if (const size_t star = map.find('*'); star != std::string_view::npos) {
        const std::string_view w = trim(map.substr(0, star));
        const char* end = w.data() + w.size();
        auto [ptr, ec] = std::from_chars(w.data(), end, term.weight);
        if (ec != std::errc() || ptr != end || !(term.weight > 0) ||
            !std::isfinite(term.weight))
            return Error{std::string(option) + ": weight '" + std::string(w) +
                         "' is not a positive number"};
        map = trim(map.substr(star + 1));
    }
    term.channel = map_channel_index(map);
    if (term.channel < 0)
        return Error{unknown_map_message(option, map)};
    return term;
}

} // namespace

Expected<Criterion> parse_criterion(std::string_view option, std::string_view text) {
    Criterion criterion;
    if (const std::string_view t = trim(text); t.starts_with("rss(")) {
        if (!t.ends_with(")"))
            return Error{std::string(option) + ": '" + std::string(t) +
                         "' opens rss( without closing it"};
        criterion.quadrature = true;
        text = t.substr(4, t.size() - 5);
    }
    double total = 0;
    for (std::string_view part : split(text, '+')) {
        auto term = parse_term(option, part);
        if (!term)
            return Error{term.error()};
        for (const Criterion::Term& t : criterion.terms)
            if (t.channel == term->channel)
                return Error{std::string(option) + ": map '" +
                             map_channel_names()[size_t(t.channel)] + "' given twice"};
        total += term->weight;
        criterion.terms.push_back(*term);
    }
    if (criterion.terms.empty())
        return Error{std::string(option) + ": no map given"};
    // Each weight is finite; their sum may not be, and dividing by it gives 0s.
    if (!std::isfinite(total))
        return Error{std::string(option) + ": the weights of '" + std::string(text) +
                     "' add up to more than a double holds"};
    for (Criterion::Term& t : criterion.terms)
        t.weight = criterion.terms.size() == 1 ? 1 : t.weight / total;
    return criterion;
}

const Criterion& default_criterion() {
    static const Criterion criterion = *parse_criterion("--criterion", kDefaultCriterion);
    return criterion;
}

std::vector<float> criterion_map(const Criterion& criterion,
                                 std::vector<std::vector<float>> term_maps) {
    if (term_maps.size() == 1)
        return std::move(term_maps[0]);
    const size_t pixels = term_maps.empty() ? 0 : term_maps[0].size();
    const int power = criterion.quadrature ? 2 : 1;
    auto raised = [power](double v) { return power == 2 ? v * v : v; };
    std::vector<double> sum(pixels, 0.0);
    for (size_t t = 0; t < term_maps.size(); ++t) {
        double mean = 0;
        for (float v : term_maps[t])
            mean += raised(v);
        mean /= double(pixels);
        if (!(mean > 0))
            continue;
        const double scale = criterion.terms[t].weight / mean;
        for (size_t p = 0; p < pixels; ++p)
            sum[p] += scale * raised(term_maps[t][p]);
    }
    std::vector<float> map(pixels);
    for (size_t p = 0; p < pixels; ++p)
        map[p] = float(power == 2 ? std::sqrt(sum[p]) : sum[p]);
    return map;
}

} // namespace pixent
