// A small JSON reader for sharp_eval's own records (host tool code: allocates).
// Enough of RFC 8259 for files the tool writes itself: objects keep their key
// order, numbers keep their text (so a double written with %.17g reads back
// as the same bits), strings understand the escapes the writer emits
// (\" \\ \n \t \uXXXX below 0x80). Errors name the byte offset.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace sharp::tools {

struct JsonValue {
  enum class Type { kNull, kBool, kNumber, kString, kArray, kObject };
  Type type = Type::kNull;
  bool boolean = false;
  double number = 0.0;
  std::string text;  // a string's value, or a number's text
  std::vector<JsonValue> items;                          // array
  std::vector<std::pair<std::string, JsonValue>> members;  // object, in file order

  // The member `key` of an object, or null (not an object, or no such key).
  const JsonValue* Find(const std::string& key) const;
  bool IsNull() const { return type == Type::kNull; }
};

bool ParseJson(const std::string& text, JsonValue* out, std::string* error);

// A JSON string literal (quotes included); bytes >= 0x80 pass through (UTF-8).
std::string JsonQuote(const std::string& s);

}  // namespace sharp::tools
