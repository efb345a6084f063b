// RGB image helpers and PNG I/O through libpng (setjmp error handling kept in one place).
#include "render/image.hpp"

#include "files/atomic_file.hpp"

#include <png.h>

#include <algorithm>
#include <csetjmp>
#include <cstdio>
#include <memory>
#include <string>

#include <fmt/format.h>

namespace deepbin::render {

Image::Image(int width_px, int height_px, Rgb8 fill) : width(width_px), height(height_px) {
  if (width_px <= 0 || height_px <= 0) {
    throw ImageError(fmt::format("Image: size {} x {} px is not positive", width_px, height_px));
  }
  rgb.resize(static_cast<std::size_t>(width) * height * 3);
  for (std::size_t i = 0; i < rgb.size(); i += 3) std::copy(fill.begin(), fill.end(), rgb.begin() + i);
}

Rgb8 Image::at(int x, int y) const {
  if (x < 0 || y < 0 || x >= width || y >= height) {
    throw ImageError(fmt::format("Image::at: pixel ({}, {}) outside {} x {}", x, y, width, height));
  }
  const std::size_t i = (static_cast<std::size_t>(y) * width + x) * 3;
  return {rgb[i], rgb[i + 1], rgb[i + 2]};
}

void Image::set(int x, int y, Rgb8 color) {
  if (x < 0 || y < 0 || x >= width || y >= height) {
    throw ImageError(fmt::format("Image::set: pixel ({}, {}) outside {} x {}", x, y, width, height));
  }
  const std::size_t i = (static_cast<std::size_t>(y) * width + x) * 3;
  std::copy(color.begin(), color.end(), rgb.begin() + i);
}

void fillRect(Image& image, int x0, int y0, int x1, int y1, Rgb8 color) {
  x0 = std::max(x0, 0);
  y0 = std::max(y0, 0);
  x1 = std::min(x1, image.width);
  y1 = std::min(y1, image.height);
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) image.set(x, y, color);
}

void drawBorder(Image& image, Rgb8 color, int t) {
  fillRect(image, 0, 0, image.width, t, color);
  fillRect(image, 0, image.height - t, image.width, image.height, color);
  fillRect(image, 0, 0, t, image.height, color);
  fillRect(image, image.width - t, 0, image.width, image.height, color);
}

Image downscale(const Image& image, int factor) {
  if (factor < 1) throw ImageError(fmt::format("downscale: factor {} is below 1", factor));
  if (factor == 1) return image;
  Image out(std::max(1, image.width / factor), std::max(1, image.height / factor));
  for (int y = 0; y < out.height; ++y) {
    for (int x = 0; x < out.width; ++x) {
      int sum[3] = {0, 0, 0}, n = 0;
      for (int dy = 0; dy < factor; ++dy) {
        for (int dx = 0; dx < factor; ++dx) {
          const int sx = x * factor + dx, sy = y * factor + dy;
          if (sx >= image.width || sy >= image.height) continue;
          const Rgb8 c = image.at(sx, sy);
          for (int k = 0; k < 3; ++k) sum[k] += c[k];
          ++n;
        }
      }
      out.set(x, y, {static_cast<std::uint8_t>(sum[0] / n), static_cast<std::uint8_t>(sum[1] / n),
                     static_cast<std::uint8_t>(sum[2] / n)});
    }
  }
  return out;
}

Image contactSheet(const std::vector<Image>& tiles, int columns, int gap_px, Rgb8 background) {
  if (tiles.empty()) throw ImageError("contactSheet: no tiles");
  if (columns < 1) throw ImageError(fmt::format("contactSheet: columns {} is below 1", columns));
  int cell_w = 0, cell_h = 0;
  for (const Image& t : tiles) {
    cell_w = std::max(cell_w, t.width);
    cell_h = std::max(cell_h, t.height);
  }
  const int cols = std::min<int>(columns, static_cast<int>(tiles.size()));
  const int rows = (static_cast<int>(tiles.size()) + cols - 1) / cols;
  Image sheet(cols * cell_w + (cols + 1) * gap_px, rows * cell_h + (rows + 1) * gap_px, background);
  for (std::size_t i = 0; i < tiles.size(); ++i) {
    const int x0 = gap_px + static_cast<int>(i % cols) * (cell_w + gap_px);
    const int y0 = gap_px + static_cast<int>(i / cols) * (cell_h + gap_px);
    for (int y = 0; y < tiles[i].height; ++y)
      for (int x = 0; x < tiles[i].width; ++x) sheet.set(x0 + x, y0 + y, tiles[i].at(x, y));
  }
  return sheet;
}

namespace {
struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};
using File = std::unique_ptr<std::FILE, FileCloser>;

// libpng's output into memory (the file is then written atomically).
void appendToString(png_structp png, png_bytep data, png_size_t size) {
  static_cast<std::string*>(png_get_io_ptr(png))->append(reinterpret_cast<const char*>(data), size);
}
void flushNothing(png_structp) {}
}  // namespace

void writePng(const std::filesystem::path& path, const Image& image) {
  if (image.width <= 0 || image.height <= 0 || image.rgb.size() != static_cast<std::size_t>(image.width) * image.height * 3) {
    throw ImageError(fmt::format("writePng '{}': image {} x {} with {} bytes is inconsistent", path.string(),
                                 image.width, image.height, image.rgb.size()));
  }
  std::string encoded;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!png || !info) {
    png_destroy_write_struct(&png, &info);
    throw ImageError(fmt::format("writePng '{}': libpng initialisation failed", path.string()));
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    throw ImageError(fmt::format("writePng '{}': libpng failed while writing", path.string()));
  }
  png_set_write_fn(png, &encoded, appendToString, flushNothing);
  // Fast filters and a low compression level: snapshots are many and written often.
  png_set_compression_level(png, 3);
  png_set_filter(png, 0, PNG_FILTER_SUB | PNG_FILTER_UP);
  png_set_IHDR(png, info, static_cast<png_uint_32>(image.width), static_cast<png_uint_32>(image.height), 8,
               PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  for (int y = 0; y < image.height; ++y) {
    png_write_row(png, const_cast<png_bytep>(image.rgb.data() + static_cast<std::size_t>(y) * image.width * 3));
  }
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  try {
    writeFileAtomically(path, encoded);
  } catch (const FileError& error) {
    throw ImageError(fmt::format("writePng: {}", error.what()));
  }
}

Image readPng(const std::filesystem::path& path) {
  File file(std::fopen(path.c_str(), "rb"));
  if (!file) throw ImageError(fmt::format("readPng: cannot open '{}'", path.string()));
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!png || !info) {
    png_destroy_read_struct(&png, &info, nullptr);
    throw ImageError(fmt::format("readPng '{}': libpng initialisation failed", path.string()));
  }
  Image image;
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    throw ImageError(fmt::format("readPng '{}': not a readable PNG", path.string()));
  }
  png_init_io(png, file.get());
  png_read_info(png, info);
  png_set_expand(png);
  png_set_strip_16(png);
  png_set_strip_alpha(png);
  png_set_gray_to_rgb(png);
  png_read_update_info(png, info);
  const int w = static_cast<int>(png_get_image_width(png, info));
  const int h = static_cast<int>(png_get_image_height(png, info));
  image.width = w;
  image.height = h;
  image.rgb.resize(static_cast<std::size_t>(w) * h * 3);
  std::vector<png_bytep> rows(static_cast<std::size_t>(h));
  for (int y = 0; y < h; ++y) rows[static_cast<std::size_t>(y)] = image.rgb.data() + static_cast<std::size_t>(y) * w * 3;
  png_read_image(png, rows.data());
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  return image;
}

}  // namespace deepbin::render
