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
    {"moving", RenderField::moving},
    {"stationary", RenderField::stationary},
    {"flow", RenderField::flow}};
inline constexpr std::pair<std::string_view, SpanMode> kSpanNames[] = {
    {"none", SpanMode::none}, {"static", SpanMode::fixed}, {"dynamic", SpanMode::dynamic}};

inline constexpr std::pair<std::string_view, GlyphColour> kColourNames[] = {
    {"direction", GlyphColour::direction}, {"magnitude", GlyphColour::magnitude}};
inline constexpr std::pair<std::string_view, SeedSelection> kSeedSelectionNames[] = {
    {"all", SeedSelection::all},
    {"first", SeedSelection::first},
    {"random", SeedSelection::random}};
inline constexpr std::pair<std::string_view, RenderMode> kRenderModeNames[] = {
    {"volume", RenderMode::volume},
    {"volume+span", RenderMode::volume_span},
    {"volume+span+geometry", RenderMode::volume_span_geometry},
    {"all", RenderMode::all}};

inline constexpr std::pair<std::string_view, IllustrationMode> kIllustrationModeNames[] = {
    {"none", IllustrationMode::none},
    {"toon", IllustrationMode::toon},
    {"silhouette", IllustrationMode::silhouette},
    {"toon+silhouette", IllustrationMode::toon_silhouette},
    {"hatching", IllustrationMode::hatching},
    {"hatching+surface", IllustrationMode::hatching_surface}};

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

// Sets the span and the flow geometry as the mode says: volume alone; with the
// video span; with the span, glyphs and streamlines; and "all", with the
// dynamic span and textured trace lines. Streamlines keep their step count
// when they have one.
void apply_render_mode(RenderSettings& settings, RenderMode mode);

// Steps of the streamlines a mode turns on when none are set.
inline constexpr int kModeStreamlineSteps = 20;

}  // namespace vvr::config
