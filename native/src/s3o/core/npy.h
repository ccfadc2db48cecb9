// NumPy's .npy format (version 1.0, little-endian, C order): what bundles and caches are
// made of, so that numpy alone reads them.
#pragma once

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace s3o {

// A typed n-dimensional array as read from or written to a .npy file.
struct NpyArray {
  std::string dtype;           // numpy descr: "<f4", "<f8", "<i4", "<i8", "|u1", "|b1"
  std::vector<int64_t> shape;  // C order
  std::vector<char> data;      // raw little-endian bytes, product(shape) * itemsize

  int64_t size() const;        // number of elements
  int itemsize() const;        // bytes per element
  template <typename T> const T* as() const { return reinterpret_cast<const T*>(data.data()); }
  template <typename T> T* as() { return reinterpret_cast<T*>(data.data()); }
};

// The numpy descr of a C++ element type (float -> "<f4", int32_t -> "<i4", uint8_t -> "|u1", ...).
template <typename T> std::string npy_dtype();

// Writes `array` to `path` (the file is replaced). Throws Error naming the file on failure.
void write_npy(const std::string& path, const NpyArray& array);

// Convenience: writes `count` elements of T with the given shape.
template <typename T>
void write_npy(const std::string& path, const T* values, const std::vector<int64_t>& shape) {
  NpyArray a;
  a.dtype = npy_dtype<T>();
  a.shape = shape;
  a.data.resize(a.size() * sizeof(T));
  if (!a.data.empty()) std::memcpy(a.data.data(), values, a.data.size());
  write_npy(path, a);
}

// Reads a .npy file. Throws InputError naming the file when it is missing, not a .npy, not
// version 1.x/2.x, big-endian, Fortran-ordered or truncated.
NpyArray read_npy(const std::string& path);

// Reads a .npy file and checks its dtype and number of dimensions; InputError otherwise.
NpyArray read_npy(const std::string& path, const std::string& dtype, int ndim);

}  // namespace s3o
