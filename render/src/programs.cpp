// The program registry (programs.hpp). One line per program the renderer builds.

#include "vvr/render/programs.hpp"

namespace vvr::render {

const std::vector<ProgramSpec>& registered_programs() {
    static const std::vector<ProgramSpec> programs = {
        // Render tests: an exact gradient, and the same file with SOLID defined.
        {"test_pattern", "fullscreen.vert.glsl", "test_pattern.frag.glsl", "", {}},
        {"test_solid", "fullscreen.vert.glsl", "test_pattern.frag.glsl", "", {{"SOLID", ""}}},
        // Compute test: values[i] = i * u_scale + OFFSET.
        {"test_fill", "", "", "test_fill.comp.glsl", {{"OFFSET", "7u"}}},
        // The volume renderer (volume_renderer.cpp): rays through the shell, per layout, with
        // and without empty-space skipping; the opaque video span slices.
        {"raycast", "fullscreen.vert.glsl", "raycast.frag.glsl", "", {}},
        {"raycast_skip", "fullscreen.vert.glsl", "raycast.frag.glsl", "", {{"SKIP_EMPTY", ""}}},
        {"raycast_box", "fullscreen.vert.glsl", "raycast.frag.glsl", "", {{"LAYOUT_BOX", ""}}},
        {"raycast_box_skip",
         "fullscreen.vert.glsl",
         "raycast.frag.glsl",
         "",
         {{"LAYOUT_BOX", ""}, {"SKIP_EMPTY", ""}}},
        {"span", "span.vert.glsl", "span.frag.glsl", "", {}},
        {"span_box", "span.vert.glsl", "span.frag.glsl", "", {{"LAYOUT_BOX", ""}}},
        // Flow geometry, per layout: instanced arrow glyphs and streamlines, from frame space.
        {"glyph", "glyph.vert.glsl", "glyph.frag.glsl", "", {}},
        {"glyph_box", "glyph.vert.glsl", "glyph.frag.glsl", "", {{"LAYOUT_BOX", ""}}},
        {"trace", "trace.vert.glsl", "trace.frag.glsl", "", {}},
        {"trace_box", "trace.vert.glsl", "trace.frag.glsl", "", {{"LAYOUT_BOX", ""}}},
        // The video volume's iso-surface toon shaded and outlined (SPEC §4), per layout.
        {"raycast_iso_toon",
         "fullscreen.vert.glsl",
         "raycast.frag.glsl",
         "",
         {{"ISO_SURFACE", ""}, {"TOON", ""}}},
        {"raycast_iso_silhouette",
         "fullscreen.vert.glsl",
         "raycast.frag.glsl",
         "",
         {{"ISO_SURFACE", ""}, {"SILHOUETTE", ""}}},
        {"raycast_iso_toon_silhouette",
         "fullscreen.vert.glsl",
         "raycast.frag.glsl",
         "",
         {{"ISO_SURFACE", ""}, {"TOON", ""}, {"SILHOUETTE", ""}}},
        {"raycast_box_iso_toon",
         "fullscreen.vert.glsl",
         "raycast.frag.glsl",
         "",
         {{"LAYOUT_BOX", ""}, {"ISO_SURFACE", ""}, {"TOON", ""}}},
        {"raycast_box_iso_silhouette",
         "fullscreen.vert.glsl",
         "raycast.frag.glsl",
         "",
         {{"LAYOUT_BOX", ""}, {"ISO_SURFACE", ""}, {"SILHOUETTE", ""}}},
        {"raycast_box_iso_toon_silhouette",
         "fullscreen.vert.glsl",
         "raycast.frag.glsl",
         "",
         {{"LAYOUT_BOX", ""}, {"ISO_SURFACE", ""}, {"TOON", ""}, {"SILHOUETTE", ""}}},
        // ... plain (under hatching strokes), and the video volume's strokes.
        {"raycast_iso_plain",
         "fullscreen.vert.glsl",
         "raycast.frag.glsl",
         "",
         {{"ISO_SURFACE", ""}}},
        {"raycast_box_iso_plain",
         "fullscreen.vert.glsl",
         "raycast.frag.glsl",
         "",
         {{"LAYOUT_BOX", ""}, {"ISO_SURFACE", ""}}},
        {"stroke_video", "stroke.vert.glsl", "stroke.frag.glsl", "", {{"VIDEO", ""}}},
        {"stroke_video_box",
         "stroke.vert.glsl",
         "stroke.frag.glsl",
         "",
         {{"VIDEO", ""}, {"LAYOUT_BOX", ""}}},
        // Illustration of plain volumes (illustration_renderer.cpp): hatching strokes; the
        // iso-surface plain, toon shaded, with silhouettes, or both.
        {"stroke", "stroke.vert.glsl", "stroke.frag.glsl", "", {}},
        {"iso_plain", "fullscreen.vert.glsl", "iso_surface.frag.glsl", "", {}},
        {"iso_toon", "fullscreen.vert.glsl", "iso_surface.frag.glsl", "", {{"TOON", ""}}},
        {"iso_silhouette",
         "fullscreen.vert.glsl",
         "iso_surface.frag.glsl",
         "",
         {{"SILHOUETTE", ""}}},
        {"iso_toon_silhouette",
         "fullscreen.vert.glsl",
         "iso_surface.frag.glsl",
         "",
         {{"TOON", ""}, {"SILHOUETTE", ""}}},
    };
    return programs;
}

const ProgramSpec* find_program_spec(std::string_view name) {
    for (const ProgramSpec& p : registered_programs()) {
        if (p.name == name) return &p;
    }
    return nullptr;
}

}  // namespace vvr::render
