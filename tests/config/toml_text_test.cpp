// Tests of config files as UTF-8 TOML (config/toml_text.hpp): non-ASCII comments load as the
// same config, non-ASCII strings keep their value up to the key's own check, invalid UTF-8 and
// non-ASCII outside comments and strings are refused at their line, column and byte offset.
#include "config/run_config.hpp"
#include "config/toml_text.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

namespace deepbin {
namespace {

namespace fs = std::filesystem;

std::string parseError(const std::string& text) {
  try {
    parseRunConfig(text, "run.toml");
  } catch (const ConfigError& error) {
    return error.what();
  }
  return "(no ConfigError thrown)";
}

#define EXPECT_CONTAINS(text, part) \
  EXPECT_NE(std::string(text).find(part), std::string::npos) << "'" << (text) << "' lacks '" << (part) << "'"

TEST(ConfigUtf8, NonAsciiCommentsLoadAsTheSameConfig) {
  const std::string ascii = "[sim]\nerp = 0.7\nmax_steps = 40\n[learner]\nloss = \"mse\"\n";
  // "é" (U+00E9) and U+FE4F lie where toml++ 3.3's whitespace test is undefined; "≤" does not.
  const std::string commented =
      "# réglages ≤ 1 µm 😀\n[sim] # é\nerp = 0.7 # ≤ 0.8\nmax_steps = 40  # \xef\xb9\x8f\n"
      "[learner]\nloss = \"mse\"  # ≤\n";
  const RunConfig expected = parseRunConfig(ascii, "run.toml");
  const RunConfig loaded = parseRunConfig(commented, "run.toml");
  EXPECT_EQ(dumpRunConfig(loaded), dumpRunConfig(expected));
  EXPECT_EQ(loaded.sim.erp, 0.7);
  EXPECT_NE(dumpRunConfig(loaded), dumpRunConfig(RunConfig{}));

  // The example file with a UTF-8 comment on every line loads to the same config.
  std::ifstream in(fs::path(DEEPBIN_SOURCE_DIR) / "configs" / "default.toml");
  std::string line, plain, annotated;
  while (std::getline(in, line)) {
    plain += line + "\n";
    annotated += line + (line.find('#') == std::string::npos ? "  # é ≤\n" : " é ≤\n");
  }
  ASSERT_FALSE(plain.empty());
  EXPECT_EQ(dumpRunConfig(parseRunConfig(annotated, "default.toml")),
            dumpRunConfig(parseRunConfig(plain, "default.toml")));
}

TEST(ConfigUtf8, ParserTextKeepsLinesAndTheValuesOfStrings) {
  EXPECT_EQ(config::utf8TomlForParser("a = 1 # é≤\n", "t"), "a = 1 # __\n");
  EXPECT_EQ(config::utf8TomlForParser("a = \"é😀\"\n", "t"), "a = \"\\u00E9\\U0001F600\"\n");
  EXPECT_EQ(config::utf8TomlForParser("a = 'x\\\"é'\n", "t"), "a = \"x\\\\\\\"\\u00E9\"\n");
  EXPECT_EQ(config::utf8TomlForParser("a = '''é''''\n", "t"), "a = \"\"\"\\u00E9'\"\"\"\n");
  EXPECT_EQ(config::utf8TomlForParser("a = 'x\\y' # ok\n", "t"), "a = 'x\\y' # ok\n");  // ASCII: unchanged
  EXPECT_EQ(config::utf8TomlForParser("a = \"\"\"\\\"é\"\"\"\"\n", "t"), "a = \"\"\"\\\"\\u00E9\"\"\"\"\n");
}

TEST(ConfigUtf8, NonAsciiStringsReachTheKeysChecksWithTheirValue) {
  // No key takes non-ASCII text, so these strings are refused by the key's check, which shows
  // them as written (the four kinds of TOML strings, and a quoted key).
  const std::string basic = parseError("[learner]\nloss = \"hübér ≤\"\n");
  EXPECT_CONTAINS(basic, "run.toml:2:1: [learner] loss = ");
  EXPECT_CONTAINS(basic, "hübér ≤");
  EXPECT_CONTAINS(basic, "expected 'huber' or 'mse'");
  EXPECT_CONTAINS(parseError("[learner]\nloss = 'hü\\bér'\n"), "loss = 'hü\\bér'");  // the one backslash
  EXPECT_CONTAINS(parseError("[learner]\nloss = '''\nhü'bér'''\n"), "hü'bér");
  EXPECT_CONTAINS(parseError("[learner]\nloss = \"\"\"é\\\n   ï\"\"\"\n"), "éï");
  const std::string key = parseError("[learner]\n\"lössé\" = 1\n");
  EXPECT_CONTAINS(key, "run.toml:2:1: [learner] lössé = 1: unknown key");
  // A long value is shortened in the message at a character's boundary, never inside one.
  const std::string long_value = parseError("[learner]\nloss = \"" + std::string(49, 'a') + "éééééééééé\"\n");
  EXPECT_CONTAINS(long_value, "loss = 'aaaa");
  EXPECT_CONTAINS(long_value, "ééé...:");
  EXPECT_NO_THROW(config::utf8TomlForParser("# " + long_value + "\n", "message"));  // valid UTF-8
  // An escaped non-ASCII character is no TOML escape.
  EXPECT_EQ(parseError("[learner]\nloss = \"\"\"a\\é\"\"\"\n"),
            "run.toml:2:13: TOML syntax error: unknown escape sequence '\\é' in a string");
}

TEST(ConfigUtf8, NonAsciiOutsideCommentsAndStringsIsRefused) {
  EXPECT_EQ(parseError("[sim]\nérp = 0.6\n"),
            "run.toml:2:1: non-ASCII character U+00E9 outside a comment or string (TOML keys and values other "
            "than strings are plain ASCII)");
  EXPECT_CONTAINS(parseError("[sim]\nerp = 0.6≤\n"), "run.toml:2:10: non-ASCII character U+2264 outside");
}

TEST(ConfigUtf8, InvalidUtf8IsRefusedAtItsPosition) {
  const auto message = [](int line, int column, const char* byte, int offset) {
    return "run.toml:" + std::to_string(line) + ":" + std::to_string(column) + ": invalid UTF-8 (byte " + byte +
           " at byte offset " + std::to_string(offset) + "): config files are UTF-8 TOML";
  };
  EXPECT_EQ(parseError("# ok\n# \xe2\x89\n"), message(2, 3, "0xe2", 7));           // truncated "≤"
  EXPECT_EQ(parseError("# é\x80\n"), message(1, 4, "0x80", 4));                    // stray continuation
  EXPECT_EQ(parseError("# \xc0\xaf\n"), message(1, 3, "0xc0", 2));                 // overlong "/"
  EXPECT_EQ(parseError("[sim]\nx = \"\xed\xa0\x80\"\n"), message(2, 6, "0xed", 11));  // a surrogate
  EXPECT_EQ(parseError("a = '\xf4\x90\x80\x80'\n"), message(1, 6, "0xf4", 5));       // above U+10FFFF
  EXPECT_EQ(parseError("a = 1 # \xe9"), message(1, 9, "0xe9", 8));                // Latin-1, at the end

  // From a file, named by its path.
  const fs::path dir = fs::path(DEEPBIN_BUILD_DIR) / "test_scratch" / "config_utf8";
  fs::create_directories(dir);
  const fs::path latin1 = dir / "latin1.toml";
  std::ofstream(latin1) << "[sim]\n# caf\xe9\nerp = 0.6\n";
  try {
    loadRunConfig(latin1);
    ADD_FAILURE() << "a Latin-1 config loaded";
  } catch (const ConfigError& error) {
    EXPECT_EQ(std::string(error.what()),
              latin1.string() + ":2:6: invalid UTF-8 (byte 0xe9 at byte offset 11): config files are UTF-8 TOML");
  }
  const fs::path utf8 = dir / "utf8.toml";
  std::ofstream(utf8) << "[sim]\n# café ≤ 1\nerp = 0.6\n";
  EXPECT_EQ(loadRunConfig(utf8).sim.erp, 0.6);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace deepbin
