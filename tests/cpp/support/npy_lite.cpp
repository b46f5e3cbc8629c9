#include "support/npy_lite.h"

#include <cstring>
#include <fstream>
#include <iterator>

namespace sharp::testing {
namespace {

bool Fail(std::string* error, const std::string& why) {
  if (error) *error = why;
  return false;
}

uint16_t U16(const uint8_t* p) { return static_cast<uint16_t>(p[0] | (p[1] << 8)); }
uint32_t U32(const uint8_t* p) { return U16(p) | (static_cast<uint32_t>(U16(p + 2)) << 16); }
uint64_t U64(const uint8_t* p) { return U32(p) | (static_cast<uint64_t>(U32(p + 4)) << 32); }

bool ReadFile(const std::string& path, std::vector<uint8_t>* data, std::string* error) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return Fail(error, path + ": cannot open");
  data->assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  return true;
}

// Value of 'key': in the header dict, as raw text up to the next top-level ',' or '}'.
bool DictValue(const std::string& h, const std::string& key, std::string* value) {
  const std::string k = "'" + key + "':";
  size_t p = h.find(k);
  if (p == std::string::npos) return false;
  p += k.size();
  while (p < h.size() && h[p] == ' ') ++p;
  size_t e = p;
  if (h[p] == '(') {
    e = h.find(')', p);
    if (e == std::string::npos) return false;
    ++e;
  } else if (h[p] == '\'') {
    e = h.find('\'', p + 1);
    if (e == std::string::npos) return false;
    ++e;
  } else {
    while (e < h.size() && h[e] != ',' && h[e] != '}') ++e;
  }
  *value = h.substr(p, e - p);
  return true;
}

size_t ItemSize(const std::string& descr) {
  if (descr == "<f4" || descr == "<i4") return 4;
  if (descr == "<f8" || descr == "<i8") return 8;
  if (descr == "|b1" || descr == "|u1") return 1;
  return 0;
}

}  // namespace

bool ParseNpy(const uint8_t* data, size_t size, NpyArray* out, std::string* error) {
  if (size < 10 || std::memcmp(data, "\x93NUMPY", 6) != 0) return Fail(error, "not a .npy image");
  const int major = data[6];
  size_t header_len, header_start;
  if (major == 1) {
    header_len = U16(data + 8);
    header_start = 10;
  } else if (major == 2 || major == 3) {
    if (size < 12) return Fail(error, "truncated .npy header");
    header_len = U32(data + 8);
    header_start = 12;
  } else {
    return Fail(error, ".npy version " + std::to_string(major) + " not supported");
  }
  if (header_start + header_len > size) return Fail(error, "truncated .npy header");
  const std::string h(reinterpret_cast<const char*>(data + header_start), header_len);
  std::string descr, fortran, shape;
  if (!DictValue(h, "descr", &descr) || !DictValue(h, "fortran_order", &fortran) || !DictValue(h, "shape", &shape)) {
    return Fail(error, "bad .npy header: " + h);
  }
  if (descr.size() < 2) return Fail(error, "bad descr " + descr);
  out->descr = descr.substr(1, descr.size() - 2);
  if (ItemSize(out->descr) == 0) return Fail(error, "dtype " + out->descr + " not supported");
  if (fortran != "False") return Fail(error, "Fortran-order arrays not supported");
  out->shape.clear();
  for (size_t i = 1; i + 1 < shape.size();) {
    while (i + 1 < shape.size() && (shape[i] == ' ' || shape[i] == ',')) ++i;
    if (i + 1 >= shape.size()) break;
    size_t e = i;
    while (e + 1 < shape.size() && shape[e] >= '0' && shape[e] <= '9') ++e;
    if (e == i) return Fail(error, "bad shape " + shape);
    out->shape.push_back(std::stoll(shape.substr(i, e - i)));
    i = e;
  }
  const size_t nbytes = static_cast<size_t>(out->size()) * ItemSize(out->descr);
  const size_t start = header_start + header_len;
  if (start + nbytes > size) return Fail(error, "truncated .npy data");
  out->bytes.assign(data + start, data + start + nbytes);
  return true;
}

bool ReadNpy(const std::string& path, NpyArray* out, std::string* error) {
  std::vector<uint8_t> data;
  if (!ReadFile(path, &data, error)) return false;
  std::string why;
  if (!ParseNpy(data.data(), data.size(), out, &why)) return Fail(error, path + ": " + why);
  return true;
}

bool ReadNpz(const std::string& path, std::map<std::string, NpyArray>* out, std::string* error) {
  std::vector<uint8_t> z;
  if (!ReadFile(path, &z, error)) return false;
  if (z.size() < 22) return Fail(error, path + ": not a zip archive");
  // End of central directory: the last "PK\5\6" within 64 KiB + 22 of the end.
  size_t eocd = std::string::npos;
  for (size_t i = z.size() >= 22 ? z.size() - 22 : 0;; --i) {
    if (U32(&z[i]) == 0x06054b50u) {
      eocd = i;
      break;
    }
    if (i == 0 || z.size() - i > 65535 + 22) break;
  }
  if (eocd == std::string::npos) return Fail(error, path + ": not a zip archive");
  const uint16_t entries = U16(&z[eocd + 10]);
  size_t p = U32(&z[eocd + 16]);
  if (entries == 0xffff || p == 0xffffffffu) return Fail(error, path + ": zip64 archives not supported");
  out->clear();
  for (int e = 0; e < entries; ++e) {
    if (p + 46 > z.size() || U32(&z[p]) != 0x02014b50u) return Fail(error, path + ": bad central directory");
    const uint16_t method = U16(&z[p + 10]);
    uint64_t csize = U32(&z[p + 20]);
    uint64_t usize = U32(&z[p + 24]);
    const uint16_t nlen = U16(&z[p + 28]), xlen = U16(&z[p + 30]), clen = U16(&z[p + 32]);
    uint64_t local = U32(&z[p + 42]);
    std::string name(reinterpret_cast<const char*>(&z[p + 46]), nlen);
    // zip64 extra: the 8-byte fields present are those whose 32-bit field is all ones.
    for (size_t x = p + 46 + nlen; x + 4 <= p + 46 + nlen + xlen;) {
      const uint16_t id = U16(&z[x]), len = U16(&z[x + 2]);
      if (id == 0x0001) {
        size_t q = x + 4;
        if (usize == 0xffffffffu) usize = U64(&z[q]), q += 8;
        if (csize == 0xffffffffu) csize = U64(&z[q]), q += 8;
        if (local == 0xffffffffu) local = U64(&z[q]);
      }
      x += 4 + len;
    }
    if (method != 0 || csize != usize) return Fail(error, path + ": " + name + " is compressed (use np.savez)");
    if (local + 30 > z.size() || U32(&z[local]) != 0x04034b50u) return Fail(error, path + ": bad local header");
    const size_t data = local + 30 + U16(&z[local + 26]) + U16(&z[local + 28]);
    if (data + usize > z.size()) return Fail(error, path + ": truncated entry " + name);
    if (name.size() > 4 && name.compare(name.size() - 4, 4, ".npy") == 0) name.resize(name.size() - 4);
    std::string why;
    if (!ParseNpy(&z[data], usize, &(*out)[name], &why)) return Fail(error, path + ": " + name + ": " + why);
    p += 46 + nlen + xlen + clen;
  }
  return true;
}

}  // namespace sharp::testing
