#include "libmap/mapping/contact_sheet.h"

#include <cmath>
#include <cstdio>

#include <opencv2/imgproc.hpp>

#include "libmap/core/files.h"
#include "libmap/core/image_io.h"
#include "libmap/store/map_store.h"

namespace vmap {

Status ContactSheetOptions::Validate() const {
  if (map_path.empty()) return InvalidArgument("no map file given");
  if (sequence.empty()) return InvalidArgument("--sequence must not be empty");
  if (output.empty()) return InvalidArgument("--contact-sheet needs an output file");
  if (columns < 1 || columns > 50) return InvalidArgument("--columns must be 1..50");
  if (thumb_width < 32 || thumb_width > 2000) return InvalidArgument("--thumb-width must be 32..2000");
  return Status::Ok();
}

StatusOr<ContactSheetResult> RunExportContactSheet(const ContactSheetOptions& o) {
  VMAP_RETURN_IF_ERROR(o.Validate());
  VMAP_ASSIGN_OR_RETURN(auto store, MapStore::Open(o.map_path));
  VMAP_ASSIGN_OR_RETURN(const auto seq, store->FindSequence(o.sequence));
  if (!seq) return NotFound(o.map_path.string() + ": no sequence named '" + o.sequence + "'");
  VMAP_ASSIGN_OR_RETURN(const auto keys, store->ListKeyImages(seq->id));
  if (keys.empty()) {
    return FailedPrecondition(o.map_path.string() + ": sequence '" + o.sequence +
                              "' has no key images yet (run mapctl select-keys first)");
  }
  const int thumb_h = int(std::lround(double(o.thumb_width) * seq->height / seq->width));
  const int label_h = 22;
  const int cols = std::min<int>(o.columns, int(keys.size()));
  const int rows = int((keys.size() + size_t(cols) - 1) / size_t(cols));
  cv::Mat sheet(rows * (thumb_h + label_h), cols * o.thumb_width, CV_8UC3, cv::Scalar(40, 40, 40));
  // Each label gives the distance driven from the first key image: the odometry path length, as
  // inspect and select-keys measure it.
  VMAP_ASSIGN_OR_RETURN(const auto frames, store->ListFrames(seq->id));
  const std::vector<double> along = CumulativeOdometryDistance(frames);
  ContactSheetResult result;
  for (size_t i = 0; i < keys.size(); ++i) {
    const auto& k = keys[i];
    VMAP_ASSIGN_OR_RETURN(const std::string bytes, store->ReadKeyImage(k.id));
    auto decoded = DecodeImage(bytes);
    if (!decoded.ok()) return decoded.status().WithContext(o.map_path.string() + ": key image " + std::to_string(i));
    cv::Mat img = decoded->pixels, thumb;
    if (img.channels() == 1) cv::cvtColor(img, img, cv::COLOR_GRAY2BGR);
    cv::resize(img, thumb, cv::Size(o.thumb_width, thumb_h), 0, 0, cv::INTER_AREA);
    const int x = int(i % size_t(cols)) * o.thumb_width;
    const int y = int(i / size_t(cols)) * (thumb_h + label_h);
    thumb.copyTo(sheet(cv::Rect(x, y, o.thumb_width, thumb_h)));
    char label[96];
    if (k.odometry && size_t(k.frame_index) < along.size()) {
      const double d = along[size_t(k.frame_index)] - along[size_t(keys.front().frame_index)];
      result.distance_m.push_back(d);
      std::snprintf(label, sizeof label, "#%zu  frame %lld  %.2f m", i, static_cast<long long>(k.frame_index), d);
    } else {
      result.distance_m.push_back(NAN);
      std::snprintf(label, sizeof label, "#%zu  frame %lld", i, static_cast<long long>(k.frame_index));
    }
    cv::putText(sheet, label, cv::Point(x + 4, y + thumb_h + 16), cv::FONT_HERSHEY_SIMPLEX, 0.45,
                cv::Scalar(230, 230, 230), 1, cv::LINE_AA);
  }
  VMAP_ASSIGN_OR_RETURN(const std::string png, EncodePng(sheet));
  VMAP_RETURN_IF_ERROR(WriteFileAtomic(o.output, png));
  result.key_images = int(keys.size());
  result.width = sheet.cols;
  result.height = sheet.rows;
  return result;
}

}  // namespace vmap
