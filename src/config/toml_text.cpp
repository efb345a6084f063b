// A config file's UTF-8 checked and rewritten for toml++ (see toml_text.hpp): one pass over the
// characters, tracking whether each is in a comment, a string (of the four TOML kinds) or neither.
#include "config/toml_text.hpp"

#include "config/run_config.hpp"

#include <fmt/format.h>

#include <cstddef>
#include <cstdint>

namespace deepbin::config {
namespace {

/// One decoded character: its code point and its length in bytes (0: not valid UTF-8).
struct Decoded {
  char32_t code_point = 0;
  std::size_t length = 0;
};

bool isContinuation(unsigned char byte) { return (byte & 0xC0) == 0x80; }

/// The UTF-8 sequence at text[at] (RFC 3629: shortest form, no surrogates, <= U+10FFFF).
Decoded decodeAt(std::string_view text, std::size_t at) {
  const auto byte = [&](std::size_t i) { return static_cast<unsigned char>(text[at + i]); };
  const unsigned char lead = byte(0);
  if (lead < 0x80) return {lead, 1};
  std::size_t length = 0;
  char32_t code_point = 0;
  unsigned char second_min = 0x80, second_max = 0xBF;
  if (lead >= 0xC2 && lead <= 0xDF) {
    length = 2;
    code_point = lead & 0x1F;
  } else if (lead >= 0xE0 && lead <= 0xEF) {
    length = 3;
    code_point = lead & 0x0F;
    if (lead == 0xE0) second_min = 0xA0;  // overlong below U+0800
    if (lead == 0xED) second_max = 0x9F;  // U+D800..U+DFFF: surrogates
  } else if (lead >= 0xF0 && lead <= 0xF4) {
    length = 4;
    code_point = lead & 0x07;
    if (lead == 0xF0) second_min = 0x90;  // overlong below U+10000
    if (lead == 0xF4) second_max = 0x8F;  // above U+10FFFF
  } else {
    return {};
  }
  if (at + length > text.size()) return {};
  if (byte(1) < second_min || byte(1) > second_max) return {};
  for (std::size_t i = 1; i < length; ++i) {
    if (!isContinuation(byte(i))) return {};
    code_point = (code_point << 6) | (byte(i) & 0x3F);
  }
  return {code_point, length};
}

std::string escapeOf(char32_t code_point) {
  const auto value = static_cast<std::uint32_t>(code_point);
  return code_point <= 0xFFFF ? fmt::format("\\u{:04X}", value) : fmt::format("\\U{:08X}", value);
}

enum class Context { kOutside, kComment, kBasic, kMultiLineBasic, kLiteral, kMultiLineLiteral };

class Rewriter {
 public:
  Rewriter(std::string_view text, const std::string& source_name) : text_(text), source_name_(source_name) {}

  std::string run() {
    out_.reserve(text_.size());
    // A byte order mark is no character of the file (toml++ skips it the same way).
    if (text_.substr(0, 3) == "\xEF\xBB\xBF") {
      out_ += text_.substr(0, 3);
      at_ = 3;
    }
    while (at_ < text_.size()) step();
    return std::move(out_);
  }

 private:
  [[noreturn]] void fail(const std::string& problem) const {
    throw ConfigError(fmt::format("{}:{}:{}: {}", source_name_, line_, column_, problem));
  }

  Decoded current() const {
    const Decoded decoded = decodeAt(text_, at_);
    if (decoded.length == 0) {
      fail(fmt::format("invalid UTF-8 (byte 0x{:02x} at byte offset {}): config files are UTF-8 TOML",
                       static_cast<unsigned char>(text_[at_]), at_));
    }
    return decoded;
  }
  bool startsWith(std::string_view prefix) const { return text_.substr(at_, prefix.size()) == prefix; }

  /// Moves past one character of `length` bytes, without copying it.
  void skip(const Decoded& decoded) {
    if (decoded.code_point == U'\n') {
      ++line_;
      column_ = 1;
    } else {
      ++column_;
    }
    at_ += decoded.length;
  }
  void copy(const Decoded& decoded) {
    out_ += text_.substr(at_, decoded.length);
    skip(decoded);
  }
  void copyAscii(std::size_t count) {
    for (std::size_t i = 0; i < count; ++i) copy(current());
  }

  void step() {
    const Decoded c = current();
    const bool ascii = c.code_point < 0x80;
    switch (context_) {
      case Context::kOutside: return stepOutside(c);
      case Context::kComment:
        if (c.code_point == U'\n') context_ = Context::kOutside;
        if (ascii) return copy(c);
        out_ += '_';
        return skip(c);
      case Context::kBasic:
      case Context::kMultiLineBasic: return stepBasic(c);
      case Context::kLiteral:
      case Context::kMultiLineLiteral: return stepConvertedLiteral(c);
    }
  }

  void stepOutside(const Decoded& c) {
    if (c.code_point >= 0x80) {
      fail(fmt::format("non-ASCII character U+{:04X} outside a comment or string (TOML keys and values other "
                       "than strings are plain ASCII)",
                       static_cast<std::uint32_t>(c.code_point)));
    }
    if (c.code_point == U'#') {
      context_ = Context::kComment;
    } else if (startsWith("\"\"\"")) {
      context_ = Context::kMultiLineBasic;
      return copyAscii(3);
    } else if (c.code_point == U'"') {
      context_ = Context::kBasic;
    } else if (c.code_point == U'\'') {
      return startLiteral();
    }
    copy(c);
  }

  /// In "..." or """...""": escapes copied as they are, non-ASCII characters escaped.
  void stepBasic(const Decoded& c) {
    const bool multi_line = context_ == Context::kMultiLineBasic;
    if (c.code_point == U'\\') {
      copy(c);
      if (at_ >= text_.size()) return;
      const Decoded escaped = current();
      if (escaped.code_point >= 0x80) {
        fail(fmt::format("TOML syntax error: unknown escape sequence '\\{}' in a string",
                         text_.substr(at_, escaped.length)));
      }
      return copy(escaped);
    }
    if (c.code_point >= 0x80) {
      out_ += escapeOf(c.code_point);
      return skip(c);
    }
    if (multi_line && startsWith("\"\"\"")) {
      std::size_t run = 0;
      while (at_ + run < text_.size() && text_[at_ + run] == '"') ++run;
      context_ = Context::kOutside;
      return copyAscii(run);  // up to two of them are the string's last characters
    }
    if (!multi_line && (c.code_point == U'"' || c.code_point == U'\n')) context_ = Context::kOutside;
    copy(c);
  }

  /// At a literal string's opening quote: copies it as it is when it is ASCII, else starts
  /// writing it as the basic string of the same value.
  void startLiteral() {
    const bool multi_line = startsWith("'''");
    const std::size_t open = multi_line ? 3 : 1;
    std::size_t end = at_ + open;  // one past the closing quotes (or the end of the line / text)
    bool has_non_ascii = false;
    while (end < text_.size()) {
      const char ch = text_[end];
      if (static_cast<unsigned char>(ch) >= 0x80) has_non_ascii = true;
      if (!multi_line && (ch == '\'' || ch == '\n')) {
        ++end;
        break;
      }
      if (multi_line && text_.substr(end, 3) == "'''") {
        while (end < text_.size() && text_[end] == '\'') ++end;
        break;
      }
      ++end;
    }
    if (!has_non_ascii) {
      while (at_ < end) copy(current());
      return;
    }
    context_ = multi_line ? Context::kMultiLineLiteral : Context::kLiteral;
    out_ += multi_line ? "\"\"\"" : "\"";
    at_ += open;
    column_ += open;
  }

  /// In a literal string written as a basic one: '\' and '"' escaped, non-ASCII escaped.
  void stepConvertedLiteral(const Decoded& c) {
    const bool multi_line = context_ == Context::kMultiLineLiteral;
    if (c.code_point == U'\'' && (!multi_line || startsWith("'''"))) {
      std::size_t run = 1;
      if (multi_line) {
        while (at_ + run < text_.size() && text_[at_ + run] == '\'') ++run;
        if (run > 5) fail("TOML syntax error: more than two quotes before the end of a multi-line literal string");
        out_.append(run - 3, '\'');
      }
      out_ += multi_line ? "\"\"\"" : "\"";
      at_ += run;
      column_ += run;
      context_ = Context::kOutside;
      return;
    }
    if (!multi_line && c.code_point == U'\n') {  // unterminated: toml++ says so
      context_ = Context::kOutside;
      return copy(c);
    }
    if (c.code_point >= 0x80) {
      out_ += escapeOf(c.code_point);
      return skip(c);
    }
    if (c.code_point == U'\\' || c.code_point == U'"') out_ += '\\';
    copy(c);
  }

  std::string_view text_;
  const std::string& source_name_;
  std::string out_;
  std::size_t at_ = 0;
  std::size_t line_ = 1, column_ = 1;
  Context context_ = Context::kOutside;
};

}  // namespace

std::string utf8TomlForParser(std::string_view text, const std::string& source_name) {
  return Rewriter(text, source_name).run();
}

}  // namespace deepbin::config
