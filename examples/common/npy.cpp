#include "common/npy.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <system_error>

namespace sharp::tools {
namespace {

constexpr char kMagic[] = "\x93NUMPY";  // 6 bytes
constexpr size_t kMagicSize = 6;
// Larger arrays than this are rejected before any allocation (a tool reads
// batch tensors of a few MB; a corrupt header must not ask for terabytes).
constexpr uint64_t kMaxDataBytes = uint64_t{1} << 32;

struct DtypeInfo {
  NpyDtype dtype;
  char kind;  // 'b', 'u', 'i', 'f'
  size_t size;
  const char* descr;
};

constexpr DtypeInfo kDtypes[] = {
    {NpyDtype::kBool, 'b', 1, "|b1"},     {NpyDtype::kUint8, 'u', 1, "|u1"},
    {NpyDtype::kInt8, 'i', 1, "|i1"},     {NpyDtype::kInt32, 'i', 4, "<i4"},
    {NpyDtype::kInt64, 'i', 8, "<i8"},    {NpyDtype::kFloat32, 'f', 4, "<f4"},
    {NpyDtype::kFloat64, 'f', 8, "<f8"},
};

// Header text quoted in messages: printable ASCII only (the bytes may be anything).
std::string Printable(const std::string& s) {
  static const char kHex[] = "0123456789abcdef";
  std::string out;
  for (unsigned char c : s.substr(0, 64)) {
    if (c >= 0x20 && c < 0x7F) {
      out.push_back(static_cast<char>(c));
    } else {
      out += "\\x";
      out.push_back(kHex[c >> 4]);
      out.push_back(kHex[c & 15]);
    }
  }
  return s.size() > 64 ? out + "..." : out;
}

const DtypeInfo& Info(NpyDtype d) {
  for (const DtypeInfo& i : kDtypes) {
    if (i.dtype == d) return i;
  }
  return kDtypes[0];
}

// dtype from a descr string such as "<f4"; false with a reason otherwise.
bool DtypeFromDescr(const std::string& descr, NpyDtype* out, std::string* error) {
  if (descr.size() < 3) {
    *error = "unsupported dtype '" + Printable(descr) + "'";
    return false;
  }
  const char order = descr[0];
  const char kind = descr[1];
  const std::string size_text = descr.substr(2);
  size_t size = 0;
  for (char c : size_text) {
    if (c < '0' || c > '9' || size > 1000) {
      *error = "unsupported dtype '" + Printable(descr) + "'";
      return false;
    }
    size = size * 10 + static_cast<size_t>(c - '0');
  }
  for (const DtypeInfo& i : kDtypes) {
    if (i.kind != kind || i.size != size) continue;
    if (order == '>' && size > 1) {
      *error = "big-endian dtype '" + Printable(descr) + "' is not supported (expected little-endian)";
      return false;
    }
    if (order != '<' && order != '|' && order != '=' && !(order == '>' && size == 1)) break;
    *out = i.dtype;
    return true;
  }
  *error = "unsupported dtype '" + Printable(descr) + "' (supported: |b1 |u1 |i1 <i4 <i8 <f4 <f8)";
  return false;
}

// ---- A parser for the header's Python dict literal ------------------------
class HeaderParser {
 public:
  explicit HeaderParser(const std::string& text) : s_(text) {}

  bool Parse(std::string* descr, bool* fortran, std::vector<int64_t>* shape, std::string* error) {
    bool have_descr = false, have_fortran = false, have_shape = false;
    SkipSpace();
    if (!Consume('{')) return Fail("header is not a dict", error);
    while (true) {
      SkipSpace();
      if (Consume('}')) break;
      std::string key;
      if (!ParseString(&key)) return Fail("malformed key in header", error);
      SkipSpace();
      if (!Consume(':')) return Fail("expected ':' after key '" + Printable(key) + "'", error);
      SkipSpace();
      if (key == "descr") {
        if (!ParseString(descr)) return Fail("'descr' is not a plain string (structured dtypes are not supported)", error);
        have_descr = true;
      } else if (key == "fortran_order") {
        if (!ParseBool(fortran)) return Fail("'fortran_order' is not True/False", error);
        have_fortran = true;
      } else if (key == "shape") {
        if (!ParseShape(shape)) return Fail("'shape' is not a tuple of non-negative integers", error);
        have_shape = true;
      } else {
        return Fail("unexpected header key '" + Printable(key) + "'", error);
      }
      SkipSpace();
      if (Consume(',')) continue;
      SkipSpace();
      if (Consume('}')) break;
      return Fail("expected ',' or '}' in header", error);
    }
    SkipSpace();
    if (pos_ != s_.size()) return Fail("trailing characters after the header dict", error);
    if (!have_descr || !have_fortran || !have_shape) {
      return Fail("header lacks one of 'descr', 'fortran_order', 'shape'", error);
    }
    return true;
  }

 private:
  static bool Fail(const std::string& what, std::string* error) {
    *error = "bad .npy header: " + what;
    return false;
  }
  void SkipSpace() {
    while (pos_ < s_.size() && (s_[pos_] == ' ' || s_[pos_] == '\t' || s_[pos_] == '\n' || s_[pos_] == '\r')) ++pos_;
  }
  bool Consume(char c) {
    if (pos_ < s_.size() && s_[pos_] == c) {
      ++pos_;
      return true;
    }
    return false;
  }
  bool ParseString(std::string* out) {
    if (pos_ >= s_.size() || (s_[pos_] != '\'' && s_[pos_] != '"')) return false;
    const char quote = s_[pos_++];
    out->clear();
    while (pos_ < s_.size() && s_[pos_] != quote) {
      if (s_[pos_] == '\\') return false;  // no escapes in the keys and dtypes we accept
      out->push_back(s_[pos_++]);
    }
    return Consume(quote);
  }
  bool ParseBool(bool* out) {
    if (s_.compare(pos_, 4, "True") == 0) {
      pos_ += 4;
      *out = true;
      return true;
    }
    if (s_.compare(pos_, 5, "False") == 0) {
      pos_ += 5;
      *out = false;
      return true;
    }
    return false;
  }
  bool ParseInt(int64_t* out) {
    size_t start = pos_;
    uint64_t v = 0;
    while (pos_ < s_.size() && s_[pos_] >= '0' && s_[pos_] <= '9') {
      v = v * 10 + static_cast<uint64_t>(s_[pos_] - '0');
      if (v > (uint64_t{1} << 48)) return false;
      ++pos_;
    }
    if (pos_ < s_.size() && s_[pos_] == 'L') ++pos_;  // Python 2 long suffix
    *out = static_cast<int64_t>(v);
    return pos_ > start;
  }
  bool ParseShape(std::vector<int64_t>* shape) {
    shape->clear();
    if (!Consume('(')) return false;
    while (true) {
      SkipSpace();
      if (Consume(')')) return true;
      int64_t d = 0;
      if (!ParseInt(&d)) return false;
      shape->push_back(d);
      if (shape->size() > 32) return false;
      SkipSpace();
      if (Consume(',')) continue;
      SkipSpace();
      if (Consume(')')) return true;
      return false;
    }
  }

  const std::string& s_;
  size_t pos_ = 0;
};

bool CheckedElementCount(const std::vector<int64_t>& shape, size_t item, uint64_t* bytes) {
  uint64_t n = 1;
  for (int64_t d : shape) {
    if (d < 0) return false;
    if (d != 0 && n > kMaxDataBytes / static_cast<uint64_t>(d)) return false;
    n *= static_cast<uint64_t>(d);
  }
  if (n > kMaxDataBytes / item) return false;
  *bytes = n * item;
  return true;
}

template <class T>
T Load(const uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));  // host is little-endian (x86-64, AArch64 LE)
  return v;
}

}  // namespace

const char* NpyDescr(NpyDtype dtype) { return Info(dtype).descr; }
size_t NpyItemSize(NpyDtype dtype) { return Info(dtype).size; }

int64_t NpyArray::NumElements() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

std::string NpyArray::ShapeString() const {
  std::string s = "(";
  for (size_t i = 0; i < shape.size(); ++i) {
    if (i) s += ", ";
    s += std::to_string(shape[i]);
  }
  if (shape.size() == 1) s += ",";
  return s + ")";
}

double NpyArray::GetDouble(int64_t i) const {
  const uint8_t* p = data.data() + static_cast<size_t>(i) * NpyItemSize(dtype);
  switch (dtype) {
    case NpyDtype::kBool: return *p ? 1.0 : 0.0;
    case NpyDtype::kUint8: return *p;
    case NpyDtype::kInt8: return static_cast<int8_t>(*p);
    case NpyDtype::kInt32: return Load<int32_t>(p);
    case NpyDtype::kInt64: return static_cast<double>(Load<int64_t>(p));
    case NpyDtype::kFloat32: return Load<float>(p);
    case NpyDtype::kFloat64: return Load<double>(p);
  }
  return 0.0;
}

int64_t NpyArray::GetInt64(int64_t i) const {
  const uint8_t* p = data.data() + static_cast<size_t>(i) * NpyItemSize(dtype);
  switch (dtype) {
    case NpyDtype::kBool: return *p ? 1 : 0;
    case NpyDtype::kUint8: return *p;
    case NpyDtype::kInt8: return static_cast<int8_t>(*p);
    case NpyDtype::kInt32: return Load<int32_t>(p);
    case NpyDtype::kInt64: return Load<int64_t>(p);
    case NpyDtype::kFloat32: return static_cast<int64_t>(Load<float>(p));
    case NpyDtype::kFloat64: return static_cast<int64_t>(Load<double>(p));
  }
  return 0;
}

bool ParseNpy(const uint8_t* bytes, size_t size, NpyArray* out, std::string* error) {
  if (bytes == nullptr || size < kMagicSize + 2 || std::memcmp(bytes, kMagic, kMagicSize) != 0) {
    *error = "not a .npy file (no \\x93NUMPY magic)";
    return false;
  }
  const int major = bytes[6];
  size_t header_len = 0, header_start = 0;
  if (major == 1) {
    if (size < 10) {
      *error = "truncated .npy header";
      return false;
    }
    header_len = static_cast<size_t>(bytes[8]) | (static_cast<size_t>(bytes[9]) << 8);
    header_start = 10;
  } else if (major == 2 || major == 3) {
    if (size < 12) {
      *error = "truncated .npy header";
      return false;
    }
    header_len = static_cast<size_t>(bytes[8]) | (static_cast<size_t>(bytes[9]) << 8) |
                 (static_cast<size_t>(bytes[10]) << 16) | (static_cast<size_t>(bytes[11]) << 24);
    header_start = 12;
  } else {
    *error = "unsupported .npy format version " + std::to_string(major) + "." + std::to_string(bytes[7]);
    return false;
  }
  if (header_len > size - header_start) {
    *error = "truncated .npy header (header length " + std::to_string(header_len) + ", file " +
             std::to_string(size) + " bytes)";
    return false;
  }
  const std::string header(reinterpret_cast<const char*>(bytes + header_start), header_len);
  std::string descr;
  bool fortran = false;
  std::vector<int64_t> shape;
  if (!HeaderParser(header).Parse(&descr, &fortran, &shape, error)) return false;
  NpyDtype dtype;
  if (!DtypeFromDescr(descr, &dtype, error)) return false;
  uint64_t nbytes = 0;
  if (!CheckedElementCount(shape, NpyItemSize(dtype), &nbytes)) {
    *error = "array too large or shape invalid";
    return false;
  }
  // Fortran order is the same bytes for rank <= 1; reject it otherwise.
  if (fortran && shape.size() > 1) {
    *error = "Fortran-ordered arrays are not supported (write with np.ascontiguousarray)";
    return false;
  }
  const size_t data_start = header_start + header_len;
  const size_t available = size - data_start;
  if (available < nbytes) {
    NpyArray tmp;
    tmp.shape = shape;
    *error = "truncated data: " + Printable(descr) + " " + tmp.ShapeString() + " needs " + std::to_string(nbytes) +
             " bytes, file has " + std::to_string(available);
    return false;
  }
  if (available > nbytes) {
    *error = "file has " + std::to_string(available - nbytes) + " bytes after the array data";
    return false;
  }
  if (dtype == NpyDtype::kBool) {
    for (size_t i = 0; i < nbytes; ++i) {
      if (bytes[data_start + i] > 1) {
        *error = "bool array holds a byte other than 0 or 1";
        return false;
      }
    }
  }
  out->dtype = dtype;
  out->shape = std::move(shape);
  out->data.assign(bytes + data_start, bytes + data_start + nbytes);
  return true;
}

bool ReadNpy(const std::string& path, NpyArray* out, std::string* error) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(status)) {
    *error = path + ": no such file";
    return false;
  }
  if (!std::filesystem::is_regular_file(status)) {
    *error = path + ": not a regular file";
    return false;
  }
  const uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec || size > kMaxDataBytes + (uint64_t{1} << 20)) {
    *error = path + ": cannot determine the size or file too large";
    return false;
  }
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) {
    *error = path + ": cannot open: " + std::strerror(errno);
    return false;
  }
  std::vector<uint8_t> bytes(static_cast<size_t>(size));
  const size_t got = bytes.empty() ? 0 : std::fread(bytes.data(), 1, bytes.size(), f);
  const bool read_error = std::ferror(f) != 0;
  std::fclose(f);
  if (read_error || got != bytes.size()) {
    *error = path + ": read error";
    return false;
  }
  std::string why;
  if (!ParseNpy(bytes.data(), bytes.size(), out, &why)) {
    *error = path + ": " + why;
    return false;
  }
  return true;
}

bool SerializeNpy(const NpyArray& array, std::vector<uint8_t>* out, std::string* error) {
  uint64_t nbytes = 0;
  if (!CheckedElementCount(array.shape, NpyItemSize(array.dtype), &nbytes) || nbytes != array.data.size()) {
    *error = "array data size does not match its shape " + array.ShapeString();
    return false;
  }
  std::string dict = std::string("{'descr': '") + NpyDescr(array.dtype) + "', 'fortran_order': False, 'shape': " +
                     array.ShapeString() + ", }";
  // Version 1.0 when the padded header fits 16 bits, else 2.0; the whole
  // preamble is padded with spaces to a multiple of 64 and ends in '\n'.
  size_t prefix = 10;
  size_t total = prefix + dict.size() + 1;
  total = (total + 63) / 64 * 64;
  int major = 1;
  if (total - prefix > 65535) {
    major = 2;
    prefix = 12;
    total = ((prefix + dict.size() + 1) + 63) / 64 * 64;
  }
  const size_t header_len = total - prefix;
  dict.append(header_len - dict.size() - 1, ' ');
  dict.push_back('\n');
  out->clear();
  out->reserve(total + array.data.size());
  out->insert(out->end(), kMagic, kMagic + kMagicSize);
  out->push_back(static_cast<uint8_t>(major));
  out->push_back(0);
  out->push_back(static_cast<uint8_t>(header_len & 0xFF));
  out->push_back(static_cast<uint8_t>((header_len >> 8) & 0xFF));
  if (major == 2) {
    out->push_back(static_cast<uint8_t>((header_len >> 16) & 0xFF));
    out->push_back(static_cast<uint8_t>((header_len >> 24) & 0xFF));
  }
  out->insert(out->end(), dict.begin(), dict.end());
  out->insert(out->end(), array.data.begin(), array.data.end());
  return true;
}

bool WriteNpy(const std::string& path, const NpyArray& array, std::string* error) {
  std::vector<uint8_t> bytes;
  if (!SerializeNpy(array, &bytes, error)) {
    *error = path + ": " + *error;
    return false;
  }
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) {
    *error = path + ": cannot create: " + std::strerror(errno);
    return false;
  }
  const size_t put = std::fwrite(bytes.data(), 1, bytes.size(), f);
  const bool closed = std::fclose(f) == 0;
  if (put != bytes.size() || !closed) {
    *error = path + ": write error";
    return false;
  }
  return true;
}

NpyArray MakeFloat32Array(const std::vector<int64_t>& shape, const float* values) {
  NpyArray a;
  a.dtype = NpyDtype::kFloat32;
  a.shape = shape;
  const size_t n = static_cast<size_t>(a.NumElements());
  a.data.resize(n * sizeof(float));
  if (n) std::memcpy(a.data.data(), values, n * sizeof(float));
  return a;
}

bool ToFloat32(const NpyArray& a, std::vector<float>* out, std::string* error, bool allow_integer) {
  const bool is_float = a.dtype == NpyDtype::kFloat32 || a.dtype == NpyDtype::kFloat64;
  const bool is_int = a.dtype == NpyDtype::kInt32 || a.dtype == NpyDtype::kInt64 || a.dtype == NpyDtype::kUint8 ||
                      a.dtype == NpyDtype::kInt8;
  if (!is_float && !(allow_integer && is_int)) {
    *error = std::string("dtype ") + NpyDescr(a.dtype) + " where " + (allow_integer ? "a number" : "float32") +
             " was expected";
    return false;
  }
  const int64_t n = a.NumElements();
  out->resize(static_cast<size_t>(n));
  if (a.dtype == NpyDtype::kFloat32) {
    if (n) std::memcpy(out->data(), a.data.data(), static_cast<size_t>(n) * sizeof(float));
    return true;
  }
  for (int64_t i = 0; i < n; ++i) {
    if (a.dtype == NpyDtype::kInt64) {
      (*out)[static_cast<size_t>(i)] = static_cast<float>(a.GetInt64(i));  // int64 -> float32 directly, as torch
    } else {
      (*out)[static_cast<size_t>(i)] = static_cast<float>(a.GetDouble(i));
    }
  }
  return true;
}

bool ToInt64(const NpyArray& a, std::vector<int64_t>* out, std::string* error, bool allow_float) {
  const bool is_float = a.dtype == NpyDtype::kFloat32 || a.dtype == NpyDtype::kFloat64;
  if (is_float && !allow_float) {
    *error = std::string("dtype ") + NpyDescr(a.dtype) + " where an integer type was expected";
    return false;
  }
  const int64_t n = a.NumElements();
  out->resize(static_cast<size_t>(n));
  for (int64_t i = 0; i < n; ++i) {
    if (is_float) {
      const double v = a.GetDouble(i);
      if (!std::isfinite(v) || v != std::floor(v) || std::fabs(v) > 9.007199254740992e15) {
        *error = "non-integral value " + std::to_string(v) + " where an integer was expected";
        return false;
      }
      (*out)[static_cast<size_t>(i)] = static_cast<int64_t>(v);
    } else {
      (*out)[static_cast<size_t>(i)] = a.GetInt64(i);
    }
  }
  return true;
}

bool ToBool(const NpyArray& a, std::vector<uint8_t>* out, std::string* error) {
  if (a.dtype != NpyDtype::kBool) {
    *error = std::string("dtype ") + NpyDescr(a.dtype) + " where bool (|b1) was expected";
    return false;
  }
  out->assign(a.data.begin(), a.data.end());
  return true;
}

uint64_t Fnv1a64(const void* data, size_t size, uint64_t hash) {
  const uint8_t* p = static_cast<const uint8_t*>(data);
  for (size_t i = 0; i < size; ++i) {
    hash ^= p[i];
    hash *= 1099511628211ull;
  }
  return hash;
}

}  // namespace sharp::tools
