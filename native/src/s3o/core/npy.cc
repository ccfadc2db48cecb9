#include "s3o/core/npy.h"

#include <cstring>
#include <fstream>
#include <regex>
#include <sstream>

#include "s3o/core/error.h"

namespace s3o {

template <> std::string npy_dtype<float>() { return "<f4"; }
template <> std::string npy_dtype<double>() { return "<f8"; }
template <> std::string npy_dtype<int32_t>() { return "<i4"; }
template <> std::string npy_dtype<int64_t>() { return "<i8"; }
template <> std::string npy_dtype<uint8_t>() { return "|u1"; }

int64_t NpyArray::size() const {
  int64_t n = 1;
  for (int64_t s : shape) n *= s;
  return n;
}

int NpyArray::itemsize() const {
  if (dtype.size() < 3) return 0;
  return std::atoi(dtype.c_str() + 2);
}

static const char kMagic[] = "\x93NUMPY";

void write_npy(const std::string& path, const NpyArray& array) {
  std::ostringstream header;
  header << "{'descr': '" << array.dtype << "', 'fortran_order': False, 'shape': (";
  for (size_t i = 0; i < array.shape.size(); ++i) {
    header << array.shape[i];
    if (array.shape.size() == 1 || i + 1 < array.shape.size()) header << ",";
    if (i + 1 < array.shape.size()) header << " ";
  }
  header << "), }";
  std::string h = header.str();
  // Pad with spaces so that magic + version + length + header is a multiple of 64.
  const size_t prefix = 6 + 2 + 2;
  size_t total = prefix + h.size() + 1;
  h.append((64 - total % 64) % 64, ' ');
  h.push_back('\n');
  if (h.size() > 65535) throw Error("array header too long for " + path);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw Error("cannot write " + path + ": the folder is missing or not writable");
  out.write(kMagic, 6);
  const char version[2] = {1, 0};
  out.write(version, 2);
  const uint16_t len = static_cast<uint16_t>(h.size());
  const char len_bytes[2] = {static_cast<char>(len & 0xff), static_cast<char>(len >> 8)};
  out.write(len_bytes, 2);
  out.write(h.data(), static_cast<std::streamsize>(h.size()));
  out.write(array.data.data(), static_cast<std::streamsize>(array.data.size()));
  if (!out) throw Error("could not finish writing " + path + " (is the disk full?)");
}

NpyArray read_npy(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot open " + path + ": no such file");
  char magic[6];
  in.read(magic, 6);
  if (!in || std::memcmp(magic, kMagic, 6) != 0)
    throw InputError(path + " is not a NumPy .npy file");
  unsigned char version[2];
  in.read(reinterpret_cast<char*>(version), 2);
  uint32_t header_len = 0;
  if (version[0] == 1) {
    unsigned char b[2];
    in.read(reinterpret_cast<char*>(b), 2);
    header_len = b[0] | (b[1] << 8);
  } else if (version[0] == 2 || version[0] == 3) {
    unsigned char b[4];
    in.read(reinterpret_cast<char*>(b), 4);
    header_len = b[0] | (b[1] << 8) | (b[2] << 16) | (static_cast<uint32_t>(b[3]) << 24);
  } else {
    throw InputError(path + " uses .npy format version " + std::to_string(version[0]) +
                     ", which S3O does not read");
  }
  std::string header(header_len, '\0');
  in.read(header.data(), header_len);
  if (!in) throw InputError(path + " is truncated (its header is incomplete)");

  NpyArray a;
  std::smatch m;
  if (!std::regex_search(header, m, std::regex("'descr'\\s*:\\s*'([^']+)'")))
    throw InputError(path + " has no dtype in its header");
  a.dtype = m[1];
  if (a.dtype[0] == '>') throw InputError(path + " is big-endian; S3O reads little-endian arrays");
  if (a.dtype[0] == '=') a.dtype[0] = '<';
  if (std::regex_search(header, std::regex("'fortran_order'\\s*:\\s*True")))
    throw InputError(path + " is in Fortran order; save it in C order");
  if (!std::regex_search(header, m, std::regex("'shape'\\s*:\\s*\\(([^)]*)\\)")))
    throw InputError(path + " has no shape in its header");
  std::string dims = m[1];
  std::regex num("[0-9]+");
  for (auto it = std::sregex_iterator(dims.begin(), dims.end(), num); it != std::sregex_iterator();
       ++it)
    a.shape.push_back(std::stoll(it->str()));
  const int64_t bytes = a.size() * a.itemsize();
  if (a.itemsize() <= 0) throw InputError(path + " has an unsupported dtype " + a.dtype);
  a.data.resize(static_cast<size_t>(bytes));
  in.read(a.data.data(), bytes);
  if (in.gcount() != bytes)
    throw InputError(path + " is truncated: it holds fewer values than its shape says");
  return a;
}

NpyArray read_npy(const std::string& path, const std::string& dtype, int ndim) {
  NpyArray a = read_npy(path);
  if (a.dtype != dtype)
    throw InputError(path + " holds " + a.dtype + " values where " + dtype + " is expected");
  if (static_cast<int>(a.shape.size()) != ndim)
    throw InputError(path + " has " + std::to_string(a.shape.size()) + " dimensions where " +
                     std::to_string(ndim) + " are expected");
  return a;
}

}  // namespace s3o
