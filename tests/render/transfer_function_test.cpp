#include <gtest/gtest.h>

#include "vvr/render/transfer_function.hpp"

namespace vvr::render {
namespace {

TEST(TransferFunction, PiecewiseLinearThroughThePoints) {
    const auto tf = from_points({{0.25f, 1, 0, 0, 0.0f}, {0.75f, 0, 0, 1, 1.0f}});
    EXPECT_FLOAT_EQ(tf.rgba[0][0], 1.0f);  // constant below the first point
    EXPECT_FLOAT_EQ(tf.rgba[0][3], 0.0f);
    EXPECT_FLOAT_EQ(tf.rgba[255][2], 1.0f);  // and above the last
    const auto& mid = tf.rgba[128];          // value 128/255 ≈ 0.502
    const float w = (128.0f / 255.0f - 0.25f) / 0.5f;
    EXPECT_NEAR(mid[0], 1.0f - w, 1e-5);
    EXPECT_NEAR(mid[2], w, 1e-5);
    EXPECT_NEAR(mid[3], w, 1e-5);
    EXPECT_EQ(tf.rgba8().size(), 256u * 4u);
    EXPECT_EQ(tf.rgba8()[255 * 4 + 3], 255);
}

TEST(TransferFunction, MaxOpacityOverARange) {
    const auto tf =
        from_points({{0.0f, 0, 0, 0, 0.0f}, {0.5f, 0, 0, 0, 0.0f}, {1.0f, 1, 1, 1, 1.0f}});
    EXPECT_EQ(tf.max_opacity(0, 127), 0.0f);
    EXPECT_GT(tf.max_opacity(0, 200), 0.0f);
    EXPECT_FLOAT_EQ(tf.max_opacity(0, 255), 1.0f);
}

TEST(TransferFunction, Presets) {
    for (const char* name : {"grey", "objects", "heat"}) {
        auto tf = preset(name);
        ASSERT_TRUE(tf.ok()) << name;
    }
    const auto grey = *preset("grey");
    EXPECT_GT(grey.rgba[0][3], 0.0f);  // all of the volume is visible
    EXPECT_FLOAT_EQ(grey.rgba[200][0], 200.0f / 255.0f);
    const auto objects = *preset("objects");
    EXPECT_EQ(objects.max_opacity(0, 20), 0.0f);  // background transparent
    EXPECT_GT(objects.rgba[160][3], 0.8f);        // objects opaque
    const auto heat = *preset("heat");
    EXPECT_EQ(heat.rgba[0][3], 0.0f);
    EXPECT_GT(heat.rgba[255][0], heat.rgba[255][2]);  // fast is red
    auto bad = preset("rainbow");
    ASSERT_FALSE(bad.ok());
    EXPECT_NE(bad.error().message.find("rainbow"), std::string::npos);
    config::TransferFunctionSettings s;
    s.points = {{0.0f, 0, 1, 0, 0.5f}, {1.0f, 0, 1, 0, 0.5f}};
    EXPECT_FLOAT_EQ((*make_transfer_function(s)).rgba[10][1], 1.0f);  // points win over the preset
}

}  // namespace
}  // namespace vvr::render
