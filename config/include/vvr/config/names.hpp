#pragma once

// The names of render settings as they are written in config files, in
// control messages and in status documents: one table each, read and
// written through the same entries.

#include <string_view>
#include <utility>

#include "vvr/config/settings.hpp"

namespace vvr::config {

inline constexpr std::pair<std::string_view, Layout> kLayoutNames[] = {
    {"horseshoe", Layout::horseshoe}, {"box", Layout::box}};
inline constexpr std::pair<std::string_view, RenderField> kFieldNames[] = {
    {"intensity", RenderField::intensity},
    {"object", RenderField::object},
    {"flow", RenderField::flow}};
inline constexpr std::pair<std::string_view, SpanMode> kSpanNames[] = {
    {"none", SpanMode::none}, {"static", SpanMode::fixed}, {"dynamic", SpanMode::dynamic}};

template <typename E, std::size_t N>
constexpr std::string_view name_of(const std::pair<std::string_view, E> (&names)[N], E value) {
    for (const auto& n : names) {
        if (n.second == value) return n.first;
    }
    return {};
}

template <typename E, std::size_t N>
constexpr E value_of(const std::pair<std::string_view, E> (&names)[N], std::string_view name,
                     E otherwise) {
    for (const auto& n : names) {
        if (n.first == name) return n.second;
    }
    return otherwise;
}

// The transfer function preset made for a field (a field chosen without a
// function gets it).
constexpr std::string_view default_preset(RenderField field) {
    return field == RenderField::intensity ? "grey"
           : field == RenderField::flow    ? "heat"
                                           : "objects";
}

}  // namespace vvr::config
