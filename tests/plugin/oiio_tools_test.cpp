// The plugin through OIIO's own tools (oiiotool, iinfo, idiff) and the Python bindings,
// the way a user meets it: OIIO_LIBRARY_PATH names the build tree's plugin folder.
#include "tests/plugin/plugin_env.h"

#include <OpenImageIO/imageio.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <filesystem>

namespace pixent::test {
namespace {

namespace fs = std::filesystem;

const std::string kOiiotool = PIXENT_TEST_OIIOTOOL;
const std::string kIinfo = PIXENT_TEST_IINFO;
const std::string kIdiff = PIXENT_TEST_IDIFF;
const std::string kPython = PIXENT_TEST_PYTHON;
const std::string kPixentSample = PIXENT_TEST_PIXENT_SAMPLE;

// The tools find the plugin through the environment, as a user's would.
std::string with_plugin(const std::string& command) {
    return "OIIO_LIBRARY_PATH=" + quote(plugin_dir()) + " " + command;
}

// An image read back as float. An EXR file lists its channels in OpenEXR's sorted
// order, not the contract's, so values are looked up by channel name.
struct Image {
    OIIO::ImageSpec spec;
    std::vector<float> pixels;

    float at(int pixel, const std::string& name) const {
        const int c = spec.channelindex(name);
        EXPECT_GE(c, 0) << "no channel " << name;
        return c < 0 ? NAN : pixels[size_t(pixel) * spec.nchannels + c];
    }
};

// Reads an image with OIIO (any format, the plugin's included) as float.
Image read_image(const std::string& path) {
    Image image;
    auto in = OIIO::ImageInput::open(path);
    EXPECT_TRUE(in) << OIIO::geterror();
    if (!in)
        return image;
    image.spec = in->spec();
    image.pixels.resize(image.spec.image_pixels() * image.spec.nchannels);
    EXPECT_TRUE(in->read_image(0, 0, 0, image.spec.nchannels, OIIO::TypeFloat,
                               image.pixels.data()))
        << in->geterror();
    return image;
}

class OiioToolsTest : public ::testing::Test {
protected:
    void SetUp() override {
        OIIO::attribute("plugin_searchpath", plugin_dir());
        m_dir = scratch_dir().string();
        m_deep = m_dir + "/ref.deep.exr";
        write_deep_fixture(m_deep, reference_fixture());
        m_name = m_deep + ".pixent";
    }
    std::string out(const std::string& file) const { return m_dir + "/" + file; }

    std::string m_dir, m_deep, m_name;
};

TEST_F(OiioToolsTest, InfoListsTheContractChannels) {
    const RunResult r = run_shell(with_plugin(kOiiotool + " --info -v " + quote(m_name)));
    ASSERT_EQ(r.status, 0) << r.err;
    std::string list;
    for (const std::string& c : contract_channels())
        list += (list.empty() ? "" : ", ") + c;
    EXPECT_NE(r.out.find("channel list: " + list + "\n"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("4 x    2, 40 channel, float pixent"), std::string::npos)
        << r.out;
    EXPECT_NE(r.out.find("pixent:blend: \"CB+CgB\""), std::string::npos) << r.out;

    const RunResult i = run_shell(with_plugin(kIinfo + " -v " + quote(m_name)));
    ASSERT_EQ(i.status, 0) << i.err;
    EXPECT_NE(i.out.find("channel list: " + list + "\n"), std::string::npos) << i.out;
}

TEST_F(OiioToolsTest, OutputEqualsTheMapsOfPixentSample) {
    ASSERT_TRUE(fs::exists(kPixentSample)) << kPixentSample << " is not built";
    const std::string maps = out("maps.exr"), viewed = out("viewed.exr");
    // pixent-sample runs without the plugin on OIIO's search path: while OIIO knows a
    // format named `pixent`, its EXR writer drops every `pixent:*` attribute as metadata
    // meant for that other format (exroutput.cpp), and the maps file would lose them.
    const RunResult s = run_shell("env -u OIIO_LIBRARY_PATH " + kPixentSample +
                                  " --quiet " + quote(m_deep) + " --maps " + quote(maps));
    ASSERT_EQ(s.status, 0) << s.err;
    const RunResult o =
        run_shell(with_plugin(kOiiotool + " " + quote(m_name) + " -o " + quote(viewed)));
    ASSERT_EQ(o.status, 0) << o.err;

    // idiff with every threshold at 0: any difference at all fails.
    const std::string zero = " -fail 0 -failpercent 0 -warn 0 -warnpercent 0 ";
    const RunResult d = run_shell(kIdiff + zero + quote(maps) + " " + quote(viewed));
    EXPECT_EQ(d.status, 0) << d.out << d.err;
    // idiff reading the plugin itself, against the maps file put in the contract's
    // channel order (idiff pairs channels by index; TIFF keeps the order it is given).
    std::string list;
    for (const std::string& c : contract_channels())
        list += (list.empty() ? "" : ",") + c;
    const std::string ordered = out("maps_ordered.tif");
    const RunResult t = run_shell(kOiiotool + " " + quote(maps) + " --ch " + list +
                                  " -o " + quote(ordered));
    ASSERT_EQ(t.status, 0) << t.err;
    const RunResult p =
        run_shell(with_plugin(kIdiff + zero + quote(ordered) + " " + quote(m_name)));
    EXPECT_EQ(p.status, 0) << p.out << p.err;

    // The same through OIIO, channel by channel: every bit.
    const Image a = read_image(maps), b = read_image(viewed), c = read_image(m_name);
    EXPECT_EQ(c.spec.channelnames, contract_channels());
    for (const Image* other : {&b, &c}) {
        EXPECT_EQ(other->spec.x, a.spec.x);
        EXPECT_EQ(other->spec.y, a.spec.y);
        EXPECT_EQ(other->spec.width, a.spec.width);
        EXPECT_EQ(other->spec.height, a.spec.height);
        ASSERT_EQ(other->spec.nchannels, a.spec.nchannels);
        for (const std::string& name : contract_channels())
            for (int pixel = 0; pixel < 8; ++pixel) {
                const float x = a.at(pixel, name), y = other->at(pixel, name);
                EXPECT_EQ(std::memcmp(&x, &y, sizeof x), 0)
                    << name << " at pixel " << pixel << ": " << x << " vs " << y;
            }
    }
    // The plugin shows the maps file's pixent: attributes, with the same types and
    // values, and no attribute the maps file lacks. (An EXR written by oiiotool while
    // the plugin is loaded has none: OIIO's writers drop metadata named after another
    // format, and `pixent` is then a format name.)
    int attributes = 0;
    for (const OIIO::ParamValue& attr : a.spec.extra_attribs) {
        const std::string name = attr.name().string();
        if (name.rfind("pixent:", 0) != 0)
            continue;
        ++attributes;
        const OIIO::ParamValue* mine = c.spec.find_attribute(name);
        ASSERT_NE(mine, nullptr) << name;
        // OpenEXR keeps a float[3] as a V3f, which OIIO reads back as a vector: compare
        // the base type and the number of values, not the aggregate.
        EXPECT_EQ(mine->type().basetype, attr.type().basetype) << name;
        EXPECT_EQ(mine->type().basevalues() * mine->nvalues(),
                  attr.type().basevalues() * attr.nvalues())
            << name;
        EXPECT_EQ(c.spec.metadata_val(*mine), a.spec.metadata_val(attr)) << name;
    }
    // delta, weights, blend, HT, HI, HTg, HIg at least (docs/file-formats.md section 4).
    EXPECT_GE(attributes, 7);
    for (const OIIO::ParamValue& attr : c.spec.extra_attribs)
        EXPECT_NE(a.spec.find_attribute(attr.name().string()), nullptr)
            << "the plugin shows " << attr.name()
            << ", the maps file has no such attribute";
}

TEST_F(OiioToolsTest, DeltaConfigBlendsColourAndGeometry) {
    const std::string file = out("delta.exr");
    const RunResult r = run_shell(with_plugin(kOiiotool + " -iconfig pixent:delta 0.2 " +
                                              quote(m_name) + " -o " + quote(file)));
    ASSERT_EQ(r.status, 0) << r.err;
    const Image image = read_image(file);
    ASSERT_EQ(image.pixels.size(), size_t(8 * 40));
    double largest = 0;
    for (int p = 0; p < 8; ++p) {
        // Eq. 20 in float; 1e-6 is a few ulps of values <= 1.
        EXPECT_NEAR(image.at(p, "blend"),
                    0.2 * image.at(p, "CB") + 0.8 * image.at(p, "CgB"), 1e-6)
            << "pixel " << p;
        largest = std::max(largest, double(image.at(p, "blend")));
    }
    EXPECT_GT(largest, 0.5) << "the fixture should blend something non-zero";
    // Pixel (1,0): CB = 0, CgB = 1 - h(0.2).
    EXPECT_NEAR(image.at(1, "blend"), 0.8 * (1 - h2(0.2)), 1e-6);
    // The same maps as pixent-sample's with --delta 0.2, bit for bit: the float 0.2 of
    // the config stands for the decimal 0.2, as the command line's text does.
    const std::string maps = out("maps.exr");
    const RunResult s =
        run_shell("env -u OIIO_LIBRARY_PATH " + kPixentSample + " --quiet --delta 0.2 " +
                  quote(m_deep) + " --maps " + quote(maps));
    ASSERT_EQ(s.status, 0) << s.err;
    const RunResult d = run_shell(kIdiff + " -fail 0 -failpercent 0 -warn 0 " +
                                  quote(maps) + " " + quote(file));
    EXPECT_EQ(d.status, 0) << d.out << d.err;
    // The options in force, as the plugin records them.
    const RunResult info = run_shell(
        with_plugin(kOiiotool + " --info -v -iconfig pixent:delta 0.2 " + quote(m_name)));
    ASSERT_EQ(info.status, 0) << info.err;
    EXPECT_NE(info.out.find("pixent:delta: 0.2\n"), std::string::npos) << info.out;
}

TEST_F(OiioToolsTest, WeightsAndBlendConfigs) {
    const std::string file = out("weights.exr");
    const RunResult r = run_shell(with_plugin(
        kOiiotool + " -iconfig pixent:weights 1,0,0 -iconfig pixent:blend C+Cg " +
        quote(m_name) + " -o " + quote(file)));
    ASSERT_EQ(r.status, 0) << r.err;
    const Image image = read_image(file);
    ASSERT_EQ(image.pixels.size(), size_t(8 * 40));
    for (int p = 0; p < 8; ++p) {
        // Eq. 16 with α = (1, 0, 0): CB = CB.R · min(R, 1); eq. 20 with C and Cg.
        EXPECT_NEAR(image.at(p, "CB"),
                    image.at(p, "CB.R") * std::min(image.at(p, "R"), 1.0f), 1e-6);
        EXPECT_NEAR(image.at(p, "blend"),
                    0.5 * image.at(p, "C") + 0.5 * image.at(p, "Cg"), 1e-6);
    }
}

TEST_F(OiioToolsTest, StatsAndColormapRun) {
    // --stats, like --info, reports the inputs that follow it.
    const RunResult s = run_shell(with_plugin(kOiiotool + " --stats " + quote(m_name)));
    ASSERT_EQ(s.status, 0) << s.err;
    EXPECT_NE(s.out.find("Stats Min:"), std::string::npos) << s.out;
    const RunResult one =
        run_shell(with_plugin(kOiiotool + " " + quote(m_name) + " --ch CB --printstats"));
    ASSERT_EQ(one.status, 0) << one.err;
    // The CB channel's largest value is pixel (0,0)'s 0.5 (deep_fixture.h).
    EXPECT_NE(one.out.find("Stats Max: 0.500000"), std::string::npos) << one.out;

    const std::string png = out("cb.png");
    const RunResult c =
        run_shell(with_plugin(kOiiotool + " " + quote(m_name) +
                              " --ch CB --colormap blue-red -o " + quote(png)));
    ASSERT_EQ(c.status, 0) << c.err;
    const Image image = read_image(png);
    EXPECT_EQ(image.spec.width, 4);
    EXPECT_EQ(image.spec.height, 2);
    EXPECT_EQ(image.spec.nchannels, 3);
    // Pixel (1,1) has CB = 0, pixel (0,0) 0.5: blue-red puts them apart.
    EXPECT_NE(image.at(0, "R"), image.at(5, "R"));
}

// The 99th percentile of the non-zero values as docs/file-formats.md ("PNG pictures")
// states it: a histogram of 1024 bins from 0 to the maximum, the upper edge of the bin
// where the count reaches 99%; 1 when no value is above 0.
float percentile_99_of_nonzero(const std::vector<float>& values) {
    float hi = 0;
    for (float v : values)
        hi = std::max(hi, v);
    if (!(hi > 0))
        return 1;
    std::vector<uint64_t> bins(1024);
    uint64_t total = 0;
    for (float v : values)
        if (v != 0) {
            bins[std::min(int(v * (1024.f / hi)), 1023)]++;
            ++total;
        }
    uint64_t seen = 0;
    for (int k = 0; k < 1024; ++k)
        if (double(seen += bins[size_t(k)]) >= 0.99 * double(total))
            return hi * float(k + 1) / 1024;
    return hi;
}

// pixent:normalize divides each map by its PNG picture's scale and clamps to [0, 1]:
// the contrasts and noise maps by the 99th percentile of their non-zero values, Q by 1;
// the colour and the ray count stay as they are.
TEST_F(OiioToolsTest, NormalizeScalesEachMapAsItsPicture) {
    const std::string deep =
        std::string(PIXENT_TEST_REPO_DIR) + "/data/deep/LowResLeftView_Balls.exr";
    const Image raw = read_image(deep + ".pixent");
    ASSERT_EQ(raw.spec.width, 764);
    const std::string file = out("normalized.exr");
    const RunResult r = run_shell(with_plugin(
        kOiiotool + " -iconfig pixent:normalize 1 " + quote(deep + ".pixent") +
        " --ch CB,Q,sigma3,R,spp -o " + quote(file)));
    ASSERT_EQ(r.status, 0) << r.err;
    const Image normal = read_image(file);
    const int pixels = int(raw.spec.image_pixels());
    ASSERT_EQ(int(normal.spec.image_pixels()), pixels);
    for (const std::string name : {"CB", "sigma3", "Q", "R", "spp"}) {
        SCOPED_TRACE(name);
        std::vector<float> values(size_t(pixels), 0.f);
        for (int i = 0; i < pixels; ++i)
            values[size_t(i)] = raw.at(i, name);
        const bool map = name == "CB" || name == "sigma3" || name == "Q";
        const float range = name == "Q" ? 1.f
                            : map       ? percentile_99_of_nonzero(values)
                                        : 1.f;
        float top = 0;
        int at_one = 0;
        for (int i = 0; i < pixels; ++i) {
            const float v = normal.at(i, name);
            const float expected =
                map ? std::min(std::max(values[size_t(i)], 0.f) / range, 1.f)
                    : values[size_t(i)];
            ASSERT_NEAR(v, expected, 1e-6f * std::max(1.f, std::abs(expected))) << i;
            if (map) {
                EXPECT_GE(v, 0.f);
                EXPECT_LE(v, 1.f);
            }
            top = std::max(top, v);
            at_one += v == 1.f;
        }
        if (name == "CB" || name == "sigma3") {
            // The brightest 1% (or less) of the non-zero values reach 1, and some do.
            EXPECT_EQ(top, 1.f);
            EXPECT_GT(at_one, 0);
            EXPECT_LT(range, *std::max_element(values.begin(), values.end()));
        }
    }
}

// pixent:criterion adds a channel `criterion`, the map the criterion shares rays out by
// (docs/file-formats.md section 5): Σ w m / mean(m) over its terms, here worked out from
// the plain channels read through OIIO.
TEST_F(OiioToolsTest, CriterionConfigAddsTheCriterionsMap) {
    const std::string deep =
        std::string(PIXENT_TEST_REPO_DIR) + "/data/deep/LowResLeftView_Balls.exr";
    const Image raw = read_image(deep + ".pixent");
    const int pixels = int(raw.spec.image_pixels());
    ASSERT_GT(pixels, 0);
    const std::string file = out("criterion.exr");
    const RunResult r = run_shell(with_plugin(
        kOiiotool + " -iconfig pixent:channels CB -iconfig pixent:criterion " +
        quote("0.25*CB+0.75*var") + " " + quote(deep + ".pixent") + " -o " +
        quote(file)));
    ASSERT_EQ(r.status, 0) << r.err;
    const Image shown = read_image(file);
    ASSERT_EQ(shown.spec.nchannels, 2);
    ASSERT_GE(shown.spec.channelindex("criterion"), 0);
    double mean_cb = 0, mean_var = 0;
    for (int i = 0; i < pixels; ++i) {
        mean_cb += raw.at(i, "CB");
        mean_var += raw.at(i, "var");
    }
    mean_cb /= pixels;
    mean_var /= pixels;
    ASSERT_GT(mean_cb, 0);
    ASSERT_GT(mean_var, 0);
    double top = 0;
    for (int i = 0; i < pixels; ++i) {
        const double expected =
            0.25 * raw.at(i, "CB") / mean_cb + 0.75 * raw.at(i, "var") / mean_var;
        ASSERT_NEAR(shown.at(i, "criterion"), expected, 1e-4 * std::max(1.0, expected))
            << i;
        EXPECT_EQ(shown.at(i, "CB"), raw.at(i, "CB")) << i;
        top = std::max(top, expected);
    }
    EXPECT_GT(top, 1); // a sum of maps divided by their means, not a map in [0, 1]

    // Normalized, it runs to 1 like its picture, criterion.png
    const std::string normal = out("criterion-normal.exr");
    const RunResult n = run_shell(with_plugin(
        kOiiotool + " -iconfig pixent:normalize 1 -iconfig pixent:criterion " +
        quote("0.25*CB+0.75*var") + " " + quote(deep + ".pixent") +
        " --ch criterion -o " + quote(normal)));
    ASSERT_EQ(n.status, 0) << n.err;
    const Image scaled = read_image(normal);
    float highest = 0;
    for (int i = 0; i < pixels; ++i) {
        const float v = scaled.at(i, "criterion");
        ASSERT_GE(v, 0.f);
        ASSERT_LE(v, 1.f);
        highest = std::max(highest, v);
    }
    EXPECT_EQ(highest, 1.f);

    // A bad criterion fails the open naming the option
    const RunResult bad =
        run_shell(with_plugin(kOiiotool + " -iconfig pixent:criterion Z " +
                              quote(deep + ".pixent") + " -o " + quote(out("bad.exr"))));
    EXPECT_NE(bad.status, 0);
    EXPECT_NE(bad.err.find("pixent:criterion"), std::string::npos) << bad.err;
}

// One command, however many opens: the open's pass (the spec's colour and geometry
// maps), and one more for the maps of the other groups that the reads of every channel
// need (docs/plugin.md, "Reading one channel").
TEST_F(OiioToolsTest, MapsAreComputedOncePerGroupPerCommand) {
    const std::string file = out("cb.exr");
    const RunResult r =
        run_shell(with_plugin("PIXENT_DEBUG=1 " + kOiiotool + " --info -v " +
                              quote(m_name) + " --stats --ch CB -o " + quote(file)));
    ASSERT_EQ(r.status, 0) << r.err;
    const auto lines = lines_starting_with(r.err, "pixent: computing maps of ");
    ASSERT_EQ(lines.size(), 2u) << r.err;
    EXPECT_EQ(lines[0], "pixent: computing maps of " + m_deep);
    // Two option sets in one command: twice that.
    const RunResult two =
        run_shell(with_plugin("PIXENT_DEBUG=1 " + kOiiotool + " " + quote(m_name) +
                              " -iconfig pixent:delta 0.2 " + quote(m_name) +
                              " --sub -o " + quote(out("diff.exr"))));
    ASSERT_EQ(two.status, 0) << two.err;
    EXPECT_EQ(lines_starting_with(two.err, "pixent: computing maps of ").size(), 4u)
        << two.err;
}

// `-i:ch=` of adjacent channels in the file's order reads those alone (oiiotool 2.4:
// read_scanlines of [15, 19) here): the open's pass makes them, and no other pass
// follows; the bits are those of `--ch`.
TEST_F(OiioToolsTest, InputChannelsReadOnlyTheOpensPass) {
    const std::string narrowed = out("narrowed.exr"), selected = out("selected.exr");
    const std::vector<std::string> names = {"CB.R", "CB.G", "CB.B", "CB"};
    const std::string list = "CB.R,CB.G,CB.B,CB";
    const RunResult n =
        run_shell(with_plugin("PIXENT_DEBUG=1 " + kOiiotool + " -i:ch=" + list + " " +
                              quote(m_name) + " -o " + quote(narrowed)));
    ASSERT_EQ(n.status, 0) << n.err;
    EXPECT_EQ(lines_starting_with(n.err, "pixent: computing maps of ").size(), 1u)
        << n.err;
    const RunResult s = run_shell(with_plugin(kOiiotool + " " + quote(m_name) + " --ch " +
                                              list + " -o " + quote(selected)));
    ASSERT_EQ(s.status, 0) << s.err;
    const Image a = read_image(narrowed), b = read_image(selected);
    ASSERT_EQ(a.spec.nchannels, 4);
    ASSERT_EQ(b.spec.nchannels, 4);
    for (const std::string& name : names)
        for (int pixel = 0; pixel < 8; ++pixel) {
            const float x = a.at(pixel, name), y = b.at(pixel, name);
            EXPECT_EQ(std::memcmp(&x, &y, sizeof x), 0) << name << " at pixel " << pixel;
        }
    EXPECT_GT(a.at(0, "CB"), 0.f);
    // A channel of another group: one pass of that group more
    const RunResult pd =
        run_shell(with_plugin("PIXENT_DEBUG=1 " + kOiiotool + " -i:ch=pd,blend " +
                              quote(m_name) + " -o " + quote(out("pd.exr"))));
    ASSERT_EQ(pd.status, 0) << pd.err;
    EXPECT_EQ(lines_starting_with(pd.err, "pixent: computing maps of ").size(), 2u)
        << pd.err;
}

// `-iconfig pixent:channels` computes the channels named (and the spec) in one pass,
// and oiiotool writes them alone, with the bits that `--ch` selects from every map.
TEST_F(OiioToolsTest, ChannelsConfigWritesThoseChannels) {
    const std::string chosen = out("chosen.exr"), selected = out("selected.exr");
    const RunResult c = run_shell(with_plugin("PIXENT_DEBUG=1 " + kOiiotool +
                                              " -iconfig pixent:channels CgB,CB " +
                                              quote(m_name) + " -o " + quote(chosen)));
    ASSERT_EQ(c.status, 0) << c.err;
    EXPECT_EQ(lines_starting_with(c.err, "pixent: computing maps of ").size(), 1u)
        << c.err;
    const RunResult s = run_shell(with_plugin(kOiiotool + " " + quote(m_name) +
                                              " --ch CB,CgB -o " + quote(selected)));
    ASSERT_EQ(s.status, 0) << s.err;
    const Image a = read_image(chosen), b = read_image(selected);
    ASSERT_EQ(a.spec.nchannels, 2);
    ASSERT_EQ(b.spec.nchannels, 2);
    for (const char* name : {"CB", "CgB"})
        for (int pixel = 0; pixel < 8; ++pixel) {
            const float x = a.at(pixel, name), y = b.at(pixel, name);
            EXPECT_EQ(std::memcmp(&x, &y, sizeof x), 0) << name << " at pixel " << pixel;
        }
    EXPECT_GT(a.at(0, "CB"), 0.f);
}

TEST_F(OiioToolsTest, BadInputsFailNamingTheFileAndWriteNothing) {
    const std::string flat = out("flat.exr");
    write_flat_exr(flat, 4, 2);
    const std::string truncated = out("truncated.deep.exr");
    write_deep_fixture(truncated, reference_fixture());
    truncate_file(truncated, 0.6);
    const std::string no_colour = out("nocolour.deep.exr");
    DeepFixture fixture = reference_fixture();
    fixture.options.colour = fixture.options.alpha = false;
    write_deep_fixture(no_colour, fixture);

    struct Case {
        std::string what, config, file;
    };
    const std::vector<Case> cases = {
        {"missing file", "", out("missing.deep.exr")},
        {"flat file", "", flat},
        {"truncated file", "", truncated},
        {"no colour channel", "", no_colour},
        {"flat data under a deep header (tests/data/bad-exr)", "",
         std::string(PIXENT_TEST_REPO_DIR) +
             "/tests/data/bad-exr/scanline_with_deepscanline_type.exr"},
        {"header claiming 12 GB (tests/data/bad-exr)", "",
         std::string(PIXENT_TEST_REPO_DIR) + "/tests/data/bad-exr/bomb.exr"},
        {"delta out of range", "-iconfig pixent:delta 2 ", m_deep},
        {"delta not a number", "-iconfig pixent:delta much ", m_deep},
        {"bad blend", "-iconfig pixent:blend CB+Z ", m_deep},
        {"unknown option", "-iconfig pixent:gamma 2 ", m_deep},
    };
    for (const Case& c : cases) {
        const std::string result = out("result.exr");
        const RunResult r = run_shell(with_plugin(
            kOiiotool + " " + c.config + quote(c.file) + ".pixent -o " + quote(result)));
        EXPECT_NE(r.status, 0) << c.what;
        EXPECT_NE((r.out + r.err).find(c.file), std::string::npos)
            << c.what << ": " << r.out << r.err;
        EXPECT_FALSE(fs::exists(result)) << c.what;
        fs::remove(result);
        // iinfo shows the plugin's own message: the deep file's name, then the reason.
        if (c.config.empty()) {
            const RunResult i =
                run_shell(with_plugin(kIinfo + " " + quote(c.file + ".pixent")));
            EXPECT_NE(i.status, 0) << c.what;
            EXPECT_NE((i.out + i.err).find(": " + c.file + ": "), std::string::npos)
                << c.what << ": " << i.out << i.err;
        }
    }
}

// OIIO 2.4's oiiotool, given no -iconfig, reports a failed open of a name that is not
// on disk as `File does not exist: "NAME"` and drops the plugin's reason (docs/plugin.md,
// Errors). iinfo prints the reason, and so does oiiotool given any -iconfig, which makes
// it open the file itself.
TEST_F(OiioToolsTest, IinfoAndIconfigShowWhyAFlatFileFails) {
    const std::string flat = out("flat.exr");
    write_flat_exr(flat, 4, 2);
    const std::string reason = flat + ": not a deep OpenEXR file (a flat image)";
    const std::string result = out("cb.exr");

    const RunResult hidden = run_shell(with_plugin(
        kOiiotool + " " + quote(flat + ".pixent") + " --ch CB -o " + quote(result)));
    EXPECT_NE(hidden.status, 0);
    EXPECT_NE(hidden.err.find("File does not exist: \"" + flat + ".pixent\""),
              std::string::npos)
        << hidden.err;
    EXPECT_EQ(hidden.err.find(reason), std::string::npos) << hidden.err;

    const RunResult info = run_shell(with_plugin(kIinfo + " " + quote(flat + ".pixent")));
    EXPECT_NE(info.status, 0);
    EXPECT_NE((info.out + info.err).find(reason), std::string::npos)
        << info.out << info.err;

    const RunResult configured =
        run_shell(with_plugin(kOiiotool + " -iconfig pixent:channels CB " +
                              quote(flat + ".pixent") + " -o " + quote(result)));
    EXPECT_NE(configured.status, 0);
    EXPECT_NE(configured.err.find(reason), std::string::npos) << configured.err;
    EXPECT_FALSE(fs::exists(result));
}

TEST_F(OiioToolsTest, PythonBindingsReadAChannel) {
    // CB of pixel (0,0) is 0.5 (deep_fixture.h); the script prints it.
    const std::string script = "import OpenImageIO as oiio\n"
                               "buf = oiio.ImageBuf('" +
                               m_name +
                               "')\n"
                               "spec = buf.spec()\n"
                               "assert buf.has_error is False, buf.geterror()\n"
                               "print(spec.channelnames.index('CB'), buf.getpixel(0, "
                               "0)[spec.channelnames.index('CB')])\n";
    const RunResult r = run_shell(with_plugin(kPython + " -c " + quote(script)));
    ASSERT_EQ(r.status, 0) << r.out << r.err;
    EXPECT_EQ(r.out, "18 0.5\n");

    // Without the environment, through the plugin_searchpath attribute.
    const std::string attribute =
        "import OpenImageIO as oiio\n"
        "oiio.attribute('plugin_searchpath', '" +
        plugin_dir() +
        "')\n"
        "inp = oiio.ImageInput.open('" +
        m_name +
        "')\n"
        "assert inp is not None, oiio.geterror()\n"
        "name = inp.format_name()\n"
        "inp.close()\n"
        "buf = oiio.ImageBuf('" +
        m_name +
        "')\n"
        "print(name, buf.spec().nchannels, round(buf.getpixel(1, 0)[22], 6))\n";
    const RunResult a =
        run_shell("env -u OIIO_LIBRARY_PATH " + kPython + " -c " + quote(attribute));
    ASSERT_EQ(a.status, 0) << a.out << a.err;
    // CgB of pixel (1,0) is 1 - h(0.2) = 0.278072.
    EXPECT_EQ(a.out, "pixent 40 0.278072\n");
}

// A two-view deep file: one subimage per part, named after it and carrying its view and
// the source's owner and comments; pixent:part picks one; oiiotool --subimage 1 reads
// the right view's maps, which pixent-sample --part 1 writes too.
TEST_F(OiioToolsTest, MultipartFilesShowEveryPartAsASubimage) {
    const std::string views = out("views.exr");
    write_two_view_fixture(views);
    const RunResult info =
        run_shell(with_plugin(kIinfo + " -v " + quote(views + ".pixent")));
    ASSERT_EQ(info.status, 0) << info.err;
    EXPECT_NE(info.out.find("2 subimages: 8x6"), std::string::npos) << info.out;
    EXPECT_NE(info.out.find("pixent:parts: \"2 parts: 0 'left' (view left, deep), 1 "
                            "'right' (view right, deep)\""),
              std::string::npos)
        << info.out;

    auto in = OIIO::ImageInput::open(views + ".pixent");
    ASSERT_TRUE(in) << OIIO::geterror();
    for (int subimage : {0, 1}) {
        SCOPED_TRACE(subimage);
        ASSERT_TRUE(in->seek_subimage(subimage, 0)) << in->geterror();
        const OIIO::ImageSpec& spec = in->spec();
        const std::string name = subimage ? "right" : "left";
        EXPECT_EQ(spec.get_string_attribute("oiio:subimagename"), name);
        EXPECT_EQ(spec.get_string_attribute("view"), name);
        EXPECT_EQ(spec.get_string_attribute("Copyright"), "pixent tests");
        EXPECT_EQ(spec.get_string_attribute("ImageDescription"), "two views");
    }
    EXPECT_FALSE(in->seek_subimage(2, 0));
    in.reset();

    // --subimage 1, pixent:part and pixent-sample --part give the same maps
    ASSERT_EQ(run_shell(with_plugin(kOiiotool + " " + quote(views) +
                                    ".pixent --subimage 1 -o " + quote(out("sub1.exr"))))
                  .status,
              0);
    ASSERT_EQ(
        run_shell(with_plugin(kOiiotool + " -iconfig pixent:part right " + quote(views) +
                              ".pixent -o " + quote(out("part.exr"))))
            .status,
        0);
    ASSERT_EQ(run_shell(quote(kPixentSample) + " " + quote(views) + " --part 1 --maps " +
                        quote(out("sample.exr")) + " --quiet")
                  .status,
              0);
    const RunResult same =
        run_shell(kIdiff + " " + quote(out("sub1.exr")) + " " + quote(out("part.exr")));
    EXPECT_EQ(same.status, 0) << same.out;
    const RunResult sample =
        run_shell(kIdiff + " " + quote(out("sub1.exr")) + " " + quote(out("sample.exr")));
    EXPECT_EQ(sample.status, 0) << sample.out;
    const RunResult left = run_shell(with_plugin(kIdiff + " " + quote(out("sub1.exr")) +
                                                 " " + quote(views) + ".pixent"));
    EXPECT_NE(left.status, 0) << "the left view's maps differ: " << left.out;

    // A part that is not there fails, naming the parts
    const RunResult bad =
        run_shell(with_plugin(kOiiotool + " -iconfig pixent:part centre " + quote(views) +
                              ".pixent -o " + quote(out("bad.exr"))));
    EXPECT_NE(bad.status, 0);
    EXPECT_NE((bad.out + bad.err).find("no part 'centre'; 2 parts: 0 'left'"),
              std::string::npos)
        << bad.out << bad.err;
    EXPECT_FALSE(fs::exists(out("bad.exr")));
}

} // namespace
} // namespace pixent::test
