// The program registry (programs.hpp). One line per program the renderer builds.

#include "vvr/render/gl/programs.hpp"

namespace vvr::render {

const std::vector<ProgramSpec>& registered_programs() {
    static const std::vector<ProgramSpec> programs = {
        // Render tests: an exact gradient, and the same file with SOLID defined.
        {"test_pattern", "common/fullscreen.vert.glsl", "test/test_pattern.frag.glsl", "", {}},
        {"test_solid",
         "common/fullscreen.vert.glsl",
         "test/test_pattern.frag.glsl",
         "",
         {{"SOLID", ""}}},
        // Compute test: values[i] = i * u_scale + OFFSET.
        {"test_fill", "", "", "test/test_fill.comp.glsl", {{"OFFSET", "7u"}}},
        // The volume renderer (volume_renderer.cpp): rays through the shell, per layout, with
        // and without empty-space skipping; the opaque video span slices.
        {"raycast", "common/fullscreen.vert.glsl", "volume/raycast.frag.glsl", "", {}},
        {"raycast_skip",
         "common/fullscreen.vert.glsl",
         "volume/raycast.frag.glsl",
         "",
         {{"SKIP_EMPTY", ""}}},
        {"raycast_box",
         "common/fullscreen.vert.glsl",
         "volume/raycast.frag.glsl",
         "",
         {{"LAYOUT_BOX", ""}}},
        {"raycast_box_skip",
         "common/fullscreen.vert.glsl",
         "volume/raycast.frag.glsl",
         "",
         {{"LAYOUT_BOX", ""}, {"SKIP_EMPTY", ""}}},
        // ... and for the object field's two channels (moving, stationary), each with its colours.
        {"raycast_two",
         "common/fullscreen.vert.glsl",
         "volume/raycast.frag.glsl",
         "",
         {{"TWO_FIELDS", ""}}},
        {"raycast_two_skip",
         "common/fullscreen.vert.glsl",
         "volume/raycast.frag.glsl",
         "",
         {{"TWO_FIELDS", ""}, {"SKIP_EMPTY", ""}}},
        {"raycast_box_two",
         "common/fullscreen.vert.glsl",
         "volume/raycast.frag.glsl",
         "",
         {{"LAYOUT_BOX", ""}, {"TWO_FIELDS", ""}}},
        {"raycast_box_two_skip",
         "common/fullscreen.vert.glsl",
         "volume/raycast.frag.glsl",
         "",
         {{"LAYOUT_BOX", ""}, {"TWO_FIELDS", ""}, {"SKIP_EMPTY", ""}}},
        {"span", "volume/span.vert.glsl", "volume/span.frag.glsl", "", {}},
        {"span_box", "volume/span.vert.glsl", "volume/span.frag.glsl", "", {{"LAYOUT_BOX", ""}}},
        // Flow geometry, per layout: instanced arrow glyphs and streamlines, from frame space.
        {"glyph", "flow/glyph.vert.glsl", "flow/glyph.frag.glsl", "", {}},
        {"glyph_box", "flow/glyph.vert.glsl", "flow/glyph.frag.glsl", "", {{"LAYOUT_BOX", ""}}},
        {"trace", "flow/trace.vert.glsl", "flow/trace.frag.glsl", "", {}},
        {"trace_box", "flow/trace.vert.glsl", "flow/trace.frag.glsl", "", {{"LAYOUT_BOX", ""}}},
        // The video volume's iso-surface toon shaded and outlined (SPEC §4), per layout.
        {"raycast_iso_toon",
         "common/fullscreen.vert.glsl",
         "volume/raycast.frag.glsl",
         "",
         {{"ISO_SURFACE", ""}, {"TOON", ""}}},
        {"raycast_iso_silhouette",
         "common/fullscreen.vert.glsl",
         "volume/raycast.frag.glsl",
         "",
         {{"ISO_SURFACE", ""}, {"SILHOUETTE", ""}}},
        {"raycast_iso_toon_silhouette",
         "common/fullscreen.vert.glsl",
         "volume/raycast.frag.glsl",
         "",
         {{"ISO_SURFACE", ""}, {"TOON", ""}, {"SILHOUETTE", ""}}},
        {"raycast_box_iso_toon",
         "common/fullscreen.vert.glsl",
         "volume/raycast.frag.glsl",
         "",
         {{"LAYOUT_BOX", ""}, {"ISO_SURFACE", ""}, {"TOON", ""}}},
        {"raycast_box_iso_silhouette",
         "common/fullscreen.vert.glsl",
         "volume/raycast.frag.glsl",
         "",
         {{"LAYOUT_BOX", ""}, {"ISO_SURFACE", ""}, {"SILHOUETTE", ""}}},
        {"raycast_box_iso_toon_silhouette",
         "common/fullscreen.vert.glsl",
         "volume/raycast.frag.glsl",
         "",
         {{"LAYOUT_BOX", ""}, {"ISO_SURFACE", ""}, {"TOON", ""}, {"SILHOUETTE", ""}}},
        // ... plain (under hatching strokes), and the video volume's strokes.
        {"raycast_iso_plain",
         "common/fullscreen.vert.glsl",
         "volume/raycast.frag.glsl",
         "",
         {{"ISO_SURFACE", ""}}},
        {"raycast_box_iso_plain",
         "common/fullscreen.vert.glsl",
         "volume/raycast.frag.glsl",
         "",
         {{"LAYOUT_BOX", ""}, {"ISO_SURFACE", ""}}},
        {"stroke_video",
         "illustration/stroke.vert.glsl",
         "illustration/stroke.frag.glsl",
         "",
         {{"VIDEO", ""}}},
        {"stroke_video_box",
         "illustration/stroke.vert.glsl",
         "illustration/stroke.frag.glsl",
         "",
         {{"VIDEO", ""}, {"LAYOUT_BOX", ""}}},
        // Illustration of plain volumes (illustration_renderer.cpp): hatching strokes; the
        // iso-surface plain, toon shaded, with silhouettes, or both.
        {"stroke", "illustration/stroke.vert.glsl", "illustration/stroke.frag.glsl", "", {}},
        {"iso_plain", "common/fullscreen.vert.glsl", "illustration/iso_surface.frag.glsl", "", {}},
        {"iso_toon",
         "common/fullscreen.vert.glsl",
         "illustration/iso_surface.frag.glsl",
         "",
         {{"TOON", ""}}},
        {"iso_silhouette",
         "common/fullscreen.vert.glsl",
         "illustration/iso_surface.frag.glsl",
         "",
         {{"SILHOUETTE", ""}}},
        {"iso_toon_silhouette",
         "common/fullscreen.vert.glsl",
         "illustration/iso_surface.frag.glsl",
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
