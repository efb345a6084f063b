// A config file's UTF-8 checked and made safe for toml++ before it parses: invalid UTF-8 refused
// with its line, column and byte offset; text outside comments and strings kept ASCII (as TOML 1.0
// has it); non-ASCII in comments and strings kept, in a form toml++ 3.3 handles without its
// undefined behaviour.
#pragma once

#include <string>
#include <string_view>

namespace deepbin::config {

/// The text to give toml++ for `text` (a config file's bytes; `source_name` names it in errors).
/// Checks that the text is valid UTF-8 (no overlong forms, no surrogates, at most U+10FFFF) and
/// that every non-ASCII character sits in a comment or a string. It then rewrites only what
/// toml++ 3.3 must not see as such: toml++ asks whether some characters (U+00A1..U+0499,
/// U+FB26..U+FEFE, "é" among them) are whitespace, and reaches __builtin_unreachable there.
///  - in a comment, each non-ASCII character becomes one '_' (comments are dropped unread);
///  - in a basic string, each becomes its escape \uXXXX or \UXXXXXXXX (the same value);
///  - a literal string ('...' or '''...''') holding one becomes the basic string of the same
///    value ("..." or """...""" with \\, \" and the escapes).
/// Lines stay as they are, and so do columns except those right of a rewritten string on its
/// line (no config key takes a non-ASCII string, so such a line is refused at its key anyway).
/// Throws ConfigError "<source>:<line>:<column>: ..." (columns count characters, as toml++'s).
std::string utf8TomlForParser(std::string_view text, const std::string& source_name);

}  // namespace deepbin::config
