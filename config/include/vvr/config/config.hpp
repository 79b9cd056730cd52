#pragma once

// Loading config/vvr.json-style files into VvrConfig (settings.hpp).

#include <functional>
#include <string>
#include <string_view>

#include <nlohmann/json_fwd.hpp>

#include "vvr/config/result.hpp"
#include "vvr/config/settings.hpp"

namespace vvr::config {

class ObjectReader;

// Parses JSON text; `origin` (a file name) prefixes syntax errors. All
// validation errors are reported at once, one per line, each with its JSON
// pointer. Errors are ErrorKind::usage.
Result<VvrConfig> parse_config(std::string_view text, std::string_view origin);

// "all", "first:N" or "random:N" (1 <= N <= 1000000), as the command line and
// the control messages write a seed selection; random_seed stays 1.
Result<SeedSelectionSettings> parse_seed_selection(std::string_view text);
std::string seed_selection_name(const SeedSelectionSettings& selection);

// Reads and parses a file; a missing or unreadable file is ErrorKind::input.
Result<VvrConfig> load_config_file(const std::string& path);

// Section readers, shared by every executable's config (vvr, vvrd).
void read_input_settings(ObjectReader& reader, InputSettings& out);
// The same keys inside another object (a daemon source), without finish().
void read_input_fields(ObjectReader& reader, InputSettings& out);
void read_pipeline_settings(ObjectReader& reader, PipelineSettings& out);
void read_render_settings(ObjectReader& reader, RenderSettings& out);
// A preset or control points (/render/transfer_function); calls finish().
void read_transfer_function_settings(ObjectReader& reader, TransferFunctionSettings& out);
// /render/illustration (and vvr illustrate's defaults); calls finish().
void read_illustration_settings(ObjectReader& reader, IllustrationSettings& out);

// The /events rule keys (vvr's whole /events; vvrd's beside store and mqtt), without finish().
void read_event_rule_fields(ObjectReader& reader, EventRuleSettings& out);

// Parses `text` and calls `read` on its root object, then reports unknown keys; every error at
// once, "origin: invalid config:" and one line per error (ErrorKind::usage).
Status read_config_json(std::string_view text, std::string_view origin,
                        const std::function<void(ObjectReader& root)>& read);
// /input, /pipeline and /render, as in vvr.json.
void read_common_sections(ObjectReader& root, InputSettings& input, PipelineSettings& pipeline,
                          RenderSettings& render);

// Parses JSON text with syntax errors reported as "origin:line:column: message".
Result<nlohmann::json> parse_json_text(std::string_view text, std::string_view origin);

// The whole file as a string; ErrorKind::input naming the file on failure.
Result<std::string> read_text_file(const std::string& path);

// A password kept in a file of its own (its first line; trailing newlines
// dropped). Errors name `key_path`, the setting that names the file, and the
// file, never the password (ErrorKind::usage).
Result<std::string> read_password_file(const std::string& path, std::string_view key_path);

}  // namespace vvr::config
