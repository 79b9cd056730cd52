#pragma once

// Strict reading of JSON into typed settings. Every problem becomes one error
// line naming its JSON pointer ("/pipeline/flow/iterations: must be in
// [1, 10000], got 0"); reading goes on after an error so all problems are
// reported at once. Unknown keys and wrong types are errors, never defaulted.

#include <array>
#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace vvr::config {

class ErrorList {
  public:
    struct Entry {
        std::string pointer;  // "/" for the root
        std::string message;
    };

    void add(std::string_view pointer, std::string_view message);
    bool empty() const { return entries_.empty(); }
    std::size_t size() const { return entries_.size(); }
    const std::vector<Entry>& entries() const { return entries_; }
    std::string joined() const;  // "pointer: message", one error per line

  private:
    std::vector<Entry> entries_;
};

// Bounds of a numeric setting. Both ends are inclusive unless marked open.
struct Range {
    double lo;
    double hi;
    bool lo_open = false;
    bool hi_open = false;
};

// Reads one JSON object. Missing keys keep the value they had (the default).
// Call finish() after the last field to report unknown keys.
class ObjectReader {
  public:
    ObjectReader(const nlohmann::json& object, std::string pointer, ErrorList& errors);

    void integer(std::string_view key, int& out, Range range);
    void unsigned64(std::string_view key, std::uint64_t& out);
    void number(std::string_view key, double& out, Range range);
    void number(std::string_view key, float& out, Range range);
    void boolean(std::string_view key, bool& out);
    void string(std::string_view key, std::string& out);

    // A string that must be one of `choices`' names.
    template <typename E>
    void choice(std::string_view key, E& out,
                std::initializer_list<std::pair<std::string_view, E>> choices) {
        std::vector<std::string_view> names;
        for (const auto& c : choices) names.push_back(c.first);
        const int i = read_choice(key, names);
        if (i >= 0) out = (choices.begin() + i)->second;
    }

    // The same with a table of names (names.hpp).
    template <typename E, std::size_t N>
    void choice(std::string_view key, E& out, const std::pair<std::string_view, E> (&choices)[N]) {
        std::vector<std::string_view> names;
        for (const auto& c : choices) names.push_back(c.first);
        const int i = read_choice(key, names);
        if (i >= 0) out = choices[i].second;
    }

    // An array of exactly out.size() numbers, each in range.
    template <std::size_t N>
    void numbers(std::string_view key, std::array<float, N>& out, Range range) {
        double values[N];
        if (read_numbers(key, values, N, range)) {
            for (std::size_t i = 0; i < N; ++i) out[i] = static_cast<float>(values[i]);
        }
    }

    // An array of objects with [min_size, max_size] elements: calls
    // element(reader) for each, the reader's pointer ending in the index.
    // Returns false (and reports) if the key holds something else.
    template <typename F>
    bool objects(std::string_view key, std::size_t min_size, std::size_t max_size, F&& element) {
        const nlohmann::json* v = array_of(key, min_size, max_size);
        if (!v) return false;
        for (std::size_t i = 0; i < array_size(*v); ++i) {
            ObjectReader r(array_element(*v, i), child(key) + "/" + std::to_string(i), errors_);
            element(r);
            r.finish();
        }
        return true;
    }

    // An array of strings (each checked to be one); false if the key is
    // missing or holds something else (reported).
    bool strings(std::string_view key, std::vector<std::string>& out);

    // A nested object; a missing key gives a reader over an empty object.
    ObjectReader object(std::string_view key);

    // Adds an error for a value that passed its own check but conflicts with another.
    void error(std::string_view key, std::string_view message);

    void finish();

    const std::string& pointer() const { return pointer_; }
    ErrorList& errors() { return errors_; }

  private:
    const nlohmann::json* find(std::string_view key);
    int read_choice(std::string_view key, const std::vector<std::string_view>& names);
    bool read_numbers(std::string_view key, double* out, std::size_t n, Range range);
    const nlohmann::json* array_of(std::string_view key, std::size_t min_size,
                                   std::size_t max_size);
    static std::size_t array_size(const nlohmann::json& array);
    static const nlohmann::json& array_element(const nlohmann::json& array, std::size_t i);
    std::string child(std::string_view key) const;

    const nlohmann::json& object_;
    std::string pointer_;
    ErrorList& errors_;
    std::vector<std::string> seen_;
    bool is_object_ = true;
};

// "number", "string", "array", ... for error messages.
std::string describe_json(const nlohmann::json& value);

}  // namespace vvr::config
