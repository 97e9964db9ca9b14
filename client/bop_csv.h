#pragma once
// Recognition results in the BOP challenge's CSV format (bop.felk.cvut.cz,
// "Format of results"): one row per detection,
//   scene_id,im_id,obj_id,score,R,t,time
// with R the 3x3 rotation row-major and t the translation in millimetres,
// both space-separated, of the model in the camera (the model's own frame,
// X_CM: the frame of its mesh file), and time the image's processing time in
// seconds. The BOP toolkit scores such a file against ground truth.

#include <string>
#include <vector>

#include "core/common/status.h"
#include "vantage/v1/recognition.pb.h"

namespace vantage::cli {

// BOP's integer object id of a model: N for a model named "obj_NNNNNN"
// (BOP's mesh file names), else 1 + its index in ListModels.
int BopObjectId(const std::string& model, const std::vector<std::string>& model_names);

// Appends the detections of one image to `path`, writing the header first
// when the file is new or empty. NOT_FOUND if it cannot be written;
// INVALID_ARGUMENT for a detection of a model not in `model_names`.
Status AppendBopCsv(const std::string& path, int scene_id, int image_id, const v1::RecognizeResponse& response,
                    const std::vector<std::string>& model_names, double time_s);

}  // namespace vantage::cli
