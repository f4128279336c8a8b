// What octrender render's flags become: --background in each form it takes, and the
// refusals that name the flag and the forms; the transfer function a run draws
// without --tf or --preset (surface, and for MIP the grey ramp).
#include "lib/render/render_options.h"

#include <gtest/gtest.h>

#include <string>

#include "format/error.h"
#include "lib/render/render_args.h"

namespace octvol {
namespace {

void expectColour(const Background& b, float r, float g, float bl) {
  EXPECT_FALSE(b.transparent);
  EXPECT_EQ(b.rgb[0], r);
  EXPECT_EQ(b.rgb[1], g);
  EXPECT_EQ(b.rgb[2], bl);
}

TEST(Background, ParsesEveryForm) {
  expectColour(parseBackground("black"), 0, 0, 0);
  expectColour(parseBackground("white"), 1, 1, 1);
  expectColour(parseBackground("grey"), 0.5f, 0.5f, 0.5f);
  expectColour(parseBackground("gray"), 0.5f, 0.5f, 0.5f);
  expectColour(parseBackground("White"), 1, 1, 1);
  EXPECT_TRUE(parseBackground("transparent").transparent);
  EXPECT_TRUE(parseBackground("TRANSPARENT").transparent);
  expectColour(parseBackground("#ff8000"), 1, 128.0f / 255.0f, 0);
  expectColour(parseBackground("#1A2b3C"), 26.0f / 255.0f, 43.0f / 255.0f, 60.0f / 255.0f);
  expectColour(parseBackground("0.25,0.5,1"), 0.25f, 0.5f, 1);
  expectColour(parseBackground("0,0,0"), 0, 0, 0);
}

// Each refusal names the flag and what it was given, and says what it takes.
TEST(Background, RefusesWithTheFormsItTakes) {
  const struct {
    const char* text;
    const char* says;
  } cases[] = {
      {"pink", "expected black, white, grey, transparent, #rrggbb, or r,g,b"},
      {"", "expected black, white, grey, transparent"},
      {"0.5,0.5", "expected black, white, grey, transparent"},
      {"0.1,0.2,0.3,0.4", "expected black, white"},
      {"1.5,0,0", "each of r,g,b must lie in 0..1"},
      {"-0.1,0,0", "each of r,g,b must lie in 0..1"},
      {"255,128,0", "for 8-bit values write #rrggbb"},
      {"#12345", "expected #rrggbb, six hex digits"},
      {"#1234567", "expected #rrggbb, six hex digits"},
      {"#12345g", "expected #rrggbb, six hex digits"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.text);
    try {
      parseBackground(c.text);
      ADD_FAILURE() << "accepted";
    } catch (const UsageError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("--background '" + std::string(c.text) + "'"), std::string::npos) << what;
      EXPECT_NE(what.find(c.says), std::string::npos) << what;
    }
  }
}

TEST(Background, TheFlagDefaultsToOpaqueBlack) {
  RenderArgs a;
  a.file = "v.octv";
  a.output = "out.png";
  expectColour(optionsFromArgs(a).background, 0, 0, 0);
  a.background = "transparent";
  EXPECT_TRUE(optionsFromArgs(a).background.transparent);
  a.background = "#ffffff";
  expectColour(optionsFromArgs(a).background, 1, 1, 1);
  a.background = "blue";
  EXPECT_THROW(optionsFromArgs(a), UsageError);
  expectColour(RenderOptions{}.background, 0, 0, 0);
}

TEST(DefaultPreset, DependsOnTheMode) {
  EXPECT_STREQ(defaultPreset(false), "surface");
  EXPECT_STREQ(defaultPreset(true), "mip");
  RenderArgs a;
  a.mip = true;
  EXPECT_EQ(optionsFromArgs(a).preset, "") << "empty: the mode's default, chosen by renderSetup()";
  a.preset = "bone";
  EXPECT_EQ(optionsFromArgs(a).preset, "bone");
}

}  // namespace
}  // namespace octvol
