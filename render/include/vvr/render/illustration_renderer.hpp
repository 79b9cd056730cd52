#pragma once

// Draws a plain volume's iso-surface as an illustration (SPEC §4): hatching
// strokes as lit line strips with depth first, then a ray per pixel that
// finds the surface and shades it with two tones and silhouettes (or as plain
// paper under the strokes), or shows the strokes alone. The volume sits in a
// box, one voxel u_voxel long, seen by the orbit camera of the box layout.
//
// Thread: the render thread (the EglContext's).

#include <array>
#include <cstdint>
#include <map>
#include <string>

#include <opencv2/core/mat.hpp>

#include "vvr/config/result.hpp"
#include "vvr/config/settings.hpp"
#include "vvr/pipeline/illustration/hatching.hpp"
#include "vvr/pipeline/illustration/scalar_volume.hpp"
#include "vvr/render/geometry.hpp"
#include "vvr/render/gl/gl.hpp"

namespace vvr::render {

// A colour of the settings (RGB in [0, 1]) as the shaders take it.
inline glm::vec3 rgb(const std::array<float, 3>& c) { return {c[0], c[1], c[2]}; }

// The uniforms of shaders/illustration/illustration.glsl: tones, silhouette
// threshold and the light (silhouette alone and hatching over the surface:
// paper instead of the light tone).
void set_illustration_uniforms(const Program& p, const config::IllustrationSettings& s,
                               const glm::vec3& light);

class IllustrationRenderer {
  public:
    static Result<IllustrationRenderer> create();

    // Strokes are kept packed (pipeline::PackedStrokes); set the volume first.
    // The field (uploaded as a float 3D texture, with the min and max of
    // its pyramid's regions of kSkipCells³ cells for skipping those without
    // the iso-value) and its strokes.
    Status set_volume(const pipeline::Volume& volume);
    static constexpr int kSkipLevel = 2;  // pipeline::Pyramid::levels index: level 4
    static constexpr int kSkipCells = 2 << kSkipLevel;
    Status set_strokes(const pipeline::Strokes& strokes);

    // BGR CV_8UC3, top row first, width × height.
    Result<cv::Mat> render(const config::IllustrationSettings& settings,
                           const config::CameraSettings& camera, int width, int height);

    struct Stats {
        int strokes = 0;  // drawn (before culling)
        int points = 0;
        double render_ms = 0.0;
    };
    const Stats& last() const { return stats_; }
    std::size_t stroke_bytes() const { return stroke_bytes_; }  // on the GPU
    const Camera& camera() const { return camera_; }
    // Where a voxel is drawn (P-space): the box from voxel 0 to voxel n − 1.
    glm::vec3 voxel_to_p(const glm::vec3& voxel) const { return voxel * voxel_; }

  private:
    IllustrationRenderer() = default;
    Status ensure_targets(int width, int height);

    std::map<std::string, Program, std::less<>> programs_;
    VertexArray vao_;
    Texture volume_;
    Texture skip_;          // RG8: the regions' quantised min and max
    glm::vec2 skip_range_;  // the values 0 and 255 stand for
    int skip_cells_ = kSkipCells;
    glm::ivec3 dims_{0};
    float voxel_ = 1.0f;
    Buffer vertices_;
    Buffer strokes_;
    std::size_t stroke_bytes_ = 0;
    std::vector<GLint> firsts_;
    std::vector<GLsizei> counts_;
    ColourDepthTarget stroke_;  // pass 1, sampled by pass 2
    Texture out_colour_;
    Framebuffer out_fb_;
    int width_ = 0, height_ = 0;
    Camera camera_;
    Stats stats_;
};

}  // namespace vvr::render
