// The JSON report of a fusion run (nlohmann-json): each step's 4x4 transform,
// fitness, RMSE and the seam-gap statistics at every stage, the global
// search, the quality figures with the verdict, and what is needed to apply
// the result elsewhere.
#pragma once
#include <nlohmann/json.hpp>
#include <string>

#include "fusion/merge.hpp"
#include "fusion/pipeline.hpp"

namespace terraseg::fusion {

struct ReportExtras {
  std::string uav_path, city_path, output_path, uav_out_path;
  size_t uav_points = 0, city_points = 0;
  MergeStats merge;
  double seconds_read = 0, seconds_fuse = 0, seconds_write = 0;
  double seconds_register = 0;  // fuse(): the registration alone (part of seconds_fuse)
  double seconds_ground_model = 0;  // the segmentation model's ground of the inputs that needed it
};

using Json = nlohmann::ordered_json;

Json gap_json(const SeamGapStats& s);
Json report_document(const FusionResult& r, const ReportExtras& extras);
std::string report_json(const FusionResult& r, const ReportExtras& extras);  // report_document, indented text
// Reads back what a report needs to apply the fusion to other geometry (mesh
// vertices): CRSs, UAV offset, final rigid transform, seam field, footprint.
// The stages are not read. Throws terraseg::Error naming the file.
FusionResult read_fusion_result(const std::string& report_path);

// Writes `doc` (indented) to `path` atomically; errors name the file.
void write_json_file(const std::string& path, const Json& doc);
// Writes the report atomically.
void write_report(const std::string& path, const FusionResult& r, const ReportExtras& extras);

}  // namespace terraseg::fusion
