// Shared by the URDF and SDF readers: an import error naming the file and the place in it,
// and the numbers of a field's text (space-separated, checked, counted).
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

namespace deepbin::xml {

/// Throws CatalogError "<file>: <where>: <problem>" (where omitted when empty).
[[noreturn]] void failIn(const std::filesystem::path& file, const std::string& where, const std::string& problem);

/// The numbers of `text` (the value of `field`), between min_count and max_count of them;
/// `allow_non_finite` lets "nan" and "inf" through. Fails naming the file, place and field.
std::vector<double> parseNumbers(const std::filesystem::path& file, const std::string& where, const std::string& field,
                                 const char* text, std::size_t min_count, std::size_t max_count,
                                 bool allow_non_finite = false);

}  // namespace deepbin::xml
