#pragma once

// Flow fields on disk, on screen and scored: Middlebury .flo files, the
// Middlebury colour-wheel picture and the endpoint error (Baker et al., "A Database and Evaluation
// Methodology for Optical Flow").

#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include <opencv2/core/mat.hpp>

#include "vvr/config/result.hpp"

namespace vvr::pipeline {

// Writes `flow` (CV_32FC2, pixels) as a .flo file: the float 202021.25 ("PIEH"),
// width and height as int32, then the (u, v) float pairs row by row, all little
// endian. Errors name the file.
Status write_flo(const std::string& path, const cv::Mat& flow);

// Reads a .flo file into a CV_32FC2 matrix. A missing or unreadable file, a
// wrong tag, an implausible size or a file of the wrong length are errors that
// name the file.
Result<cv::Mat> read_flo(const std::string& path);

// The same for the bytes of a .flo file held in memory; errors name `name`.
// The length is checked against the header before the matrix is allocated, so
// a short input claiming a huge size costs nothing.
Result<cv::Mat> read_flo_bytes(std::span<const std::uint8_t> bytes, std::string_view name);

// The Middlebury colour coding of `flow` as BGR CV_8UC3: hue is the direction,
// saturation the magnitude relative to `max_magnitude` (0: the largest
// magnitude in the field), white is no motion; magnitudes beyond the maximum are
// darkened, unknown vectors (non-finite or above 1e9) are black.
cv::Mat flow_to_colour(const cv::Mat& flow, float max_magnitude = 0.0f);

// Mean endpoint error |flow − truth| over the pixels where `valid` is non-zero
// (all pixels if `valid` is empty). Both fields CV_32FC2 of one size.
double mean_endpoint_error(const cv::Mat& flow, const cv::Mat& truth, const cv::Mat& valid = {});

}  // namespace vvr::pipeline
