#include "vvr/config/json_reader.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include <nlohmann/json.hpp>

namespace vvr::config {
namespace {

std::string format_number(double v) {
    std::ostringstream out;
    out << v;
    return out.str();
}

std::string describe_range(const Range& r) {
    return std::string(r.lo_open ? "(" : "[") + format_number(r.lo) + ", " + format_number(r.hi) +
           (r.hi_open ? ")" : "]");
}

bool in_range(double v, const Range& r) {
    const bool lo_ok = r.lo_open ? v > r.lo : v >= r.lo;
    const bool hi_ok = r.hi_open ? v < r.hi : v <= r.hi;
    return lo_ok && hi_ok;
}

// RFC 6901: '~' and '/' in a key are escaped in a pointer.
std::string escape_pointer_token(std::string_view key) {
    std::string out;
    for (char c : key) {
        if (c == '~') {
            out += "~0";
        } else if (c == '/') {
            out += "~1";
        } else {
            out += c;
        }
    }
    return out;
}

const nlohmann::json& empty_object() {
    static const nlohmann::json empty = nlohmann::json::object();
    return empty;
}

}  // namespace

void ErrorList::add(std::string_view pointer, std::string_view message) {
    entries_.push_back({std::string(pointer.empty() ? "/" : pointer), std::string(message)});
}

std::string ErrorList::joined() const {
    std::string out;
    for (const auto& e : entries_) {
        if (!out.empty()) out += '\n';
        out += e.pointer + ": " + e.message;
    }
    return out;
}

std::string describe_json(const nlohmann::json& value) {
    switch (value.type()) {
        case nlohmann::json::value_t::null:
            return "null";
        case nlohmann::json::value_t::boolean:
            return std::string("boolean ") + (value.get<bool>() ? "true" : "false");
        case nlohmann::json::value_t::string: {
            std::string s = value.get<std::string>();
            if (s.size() > 40) {
                // Cut between UTF-8 sequences, never inside one.
                std::size_t cut = 40;
                while (cut > 0 && (static_cast<unsigned char>(s[cut]) & 0xC0) == 0x80) --cut;
                s = s.substr(0, cut) + "...";
            }
            return "string " +
                   nlohmann::json(s).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
        }
        case nlohmann::json::value_t::array:
            return "an array";
        case nlohmann::json::value_t::object:
            return "an object";
        default:
            return value.dump();
    }
}

ObjectReader::ObjectReader(const nlohmann::json& object, std::string pointer, ErrorList& errors)
    : object_(object.is_object() ? object : empty_object()),
      pointer_(std::move(pointer)),
      errors_(errors),
      is_object_(object.is_object()) {
    if (!is_object_) errors_.add(pointer_, "expected an object, got " + describe_json(object));
}

std::string ObjectReader::child(std::string_view key) const {
    return pointer_ + "/" + escape_pointer_token(key);
}

const nlohmann::json* ObjectReader::find(std::string_view key) {
    seen_.emplace_back(key);
    const auto it = object_.find(std::string(key));
    return it == object_.end() ? nullptr : &*it;
}

void ObjectReader::integer(std::string_view key, int& out, Range range) {
    const nlohmann::json* v = find(key);
    if (!v) return;
    if (!v->is_number_integer()) {
        errors_.add(child(key), "expected an integer, got " + describe_json(*v));
        return;
    }
    // Compare as double so values beyond int's range are reported, not wrapped.
    const double value = v->is_number_unsigned() ? static_cast<double>(v->get<std::uint64_t>())
                                                 : static_cast<double>(v->get<std::int64_t>());
    if (!in_range(value, range)) {
        errors_.add(child(key), "must be in " + describe_range(range) + ", got " + v->dump());
        return;
    }
    out = static_cast<int>(value);
}

void ObjectReader::unsigned64(std::string_view key, std::uint64_t& out) {
    const nlohmann::json* v = find(key);
    if (!v) return;
    if (!v->is_number_unsigned()) {
        errors_.add(child(key), "expected a non-negative integer, got " + describe_json(*v));
        return;
    }
    out = v->get<std::uint64_t>();
}

void ObjectReader::number(std::string_view key, double& out, Range range) {
    const nlohmann::json* v = find(key);
    if (!v) return;
    if (!v->is_number()) {
        errors_.add(child(key), "expected a number, got " + describe_json(*v));
        return;
    }
    const auto value = v->get<double>();
    if (!std::isfinite(value) || !in_range(value, range)) {
        errors_.add(child(key), "must be in " + describe_range(range) + ", got " + v->dump());
        return;
    }
    out = value;
}

void ObjectReader::number(std::string_view key, float& out, Range range) {
    double value = out;
    const std::size_t before = errors_.size();
    number(key, value, range);
    if (errors_.size() == before) out = static_cast<float>(value);
}

void ObjectReader::boolean(std::string_view key, bool& out) {
    const nlohmann::json* v = find(key);
    if (!v) return;
    if (!v->is_boolean()) {
        errors_.add(child(key), "expected true or false, got " + describe_json(*v));
        return;
    }
    out = v->get<bool>();
}

void ObjectReader::string(std::string_view key, std::string& out) {
    const nlohmann::json* v = find(key);
    if (!v) return;
    if (!v->is_string()) {
        errors_.add(child(key), "expected a string, got " + describe_json(*v));
        return;
    }
    out = v->get<std::string>();
}

bool ObjectReader::strings(std::string_view key, std::vector<std::string>& out) {
    if (!find(key)) return false;
    const nlohmann::json* v = array_of(key, 0, 256);
    if (!v) return false;
    out.clear();
    bool ok = true;
    for (std::size_t i = 0; i < v->size(); ++i) {
        const nlohmann::json& e = (*v)[i];
        if (!e.is_string()) {
            errors_.add(child(key) + "/" + std::to_string(i),
                        "expected a string, got " + describe_json(e));
            ok = false;
            continue;
        }
        out.push_back(e.get<std::string>());
    }
    return ok;
}

int ObjectReader::read_choice(std::string_view key, const std::vector<std::string_view>& names) {
    const nlohmann::json* v = find(key);
    if (!v) return -1;
    std::string expected;
    for (const auto& n : names)
        expected += (expected.empty() ? "\"" : ", \"") + std::string(n) + "\"";
    if (!v->is_string()) {
        errors_.add(child(key), "expected one of " + expected + ", got " + describe_json(*v));
        return -1;
    }
    const auto& s = v->get_ref<const std::string&>();
    const auto it = std::find(names.begin(), names.end(), s);
    if (it == names.end()) {
        errors_.add(child(key), "expected one of " + expected + ", got " + describe_json(*v));
        return -1;
    }
    return static_cast<int>(it - names.begin());
}

bool ObjectReader::read_numbers(std::string_view key, double* out, std::size_t n, Range range) {
    const nlohmann::json* v = array_of(key, n, n);
    if (!v) return false;
    bool ok = true;
    for (std::size_t i = 0; i < n; ++i) {
        const nlohmann::json& e = (*v)[i];
        const std::string pointer = child(key) + "/" + std::to_string(i);
        if (!e.is_number()) {
            errors_.add(pointer, "expected a number, got " + describe_json(e));
            ok = false;
        } else if (!std::isfinite(e.get<double>()) || !in_range(e.get<double>(), range)) {
            errors_.add(pointer, "must be in " + describe_range(range) + ", got " + e.dump());
            ok = false;
        } else {
            out[i] = e.get<double>();
        }
    }
    return ok;
}

const nlohmann::json* ObjectReader::array_of(std::string_view key, std::size_t min_size,
                                             std::size_t max_size) {
    const nlohmann::json* v = find(key);
    if (!v) return nullptr;
    const std::string size = min_size == max_size
                                 ? std::to_string(min_size)
                                 : std::to_string(min_size) + " to " + std::to_string(max_size);
    if (!v->is_array()) {
        errors_.add(child(key), "expected an array of " + size + ", got " + describe_json(*v));
        return nullptr;
    }
    if (v->size() < min_size || v->size() > max_size) {
        errors_.add(child(key), "expected an array of " + size + ", got " +
                                    std::to_string(v->size()) + " elements");
        return nullptr;
    }
    return v;
}

std::size_t ObjectReader::array_size(const nlohmann::json& array) { return array.size(); }

const nlohmann::json& ObjectReader::array_element(const nlohmann::json& array, std::size_t i) {
    return array[i];
}

ObjectReader ObjectReader::object(std::string_view key) {
    const nlohmann::json* v = find(key);
    return ObjectReader(v ? *v : empty_object(), child(key), errors_);
}

void ObjectReader::error(std::string_view key, std::string_view message) {
    errors_.add(child(key), message);
}

void ObjectReader::finish() {
    if (!is_object_) return;
    for (const auto& [key, value] : object_.items()) {
        if (std::find(seen_.begin(), seen_.end(), key) == seen_.end()) {
            std::string known;
            for (const auto& s : seen_) known += (known.empty() ? "" : ", ") + s;
            errors_.add(child(key), "unknown key (known keys: " + known + ")");
        }
    }
}

}  // namespace vvr::config
