#include "libmap/navsim/run_plot.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <utility>
#include <vector>

#include "libmap/core/files.h"
#include "libmap/core/image_io.h"
#include "libmap/mapping/trackers.h"
#include "libmap/navsim/navsim.h"

namespace vmap::navsim {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// ---------------------------------------------------------------------------------------------
// The run as the plot needs it.

struct PlotFrame {
  double t = 0.0;
  Pose2 truth;
  bool lost = false;  // state lost or failed
  int64_t prev_key = -1;
  double lateral_m = 0.0;
};

struct PlotKey {
  int64_t index = 0;
  int64_t id = -1;
  Pose2 truth;
};

struct PlotRun {
  std::string world, route, features, law, failure;
  std::optional<bool> success;
  double goal_m = 0.05;
  std::optional<double> lateral_p95_m, lateral_max_m;  // the summary's, else of the frames
  std::optional<double> end_error_m, distance_m;
  std::optional<int64_t> key_switches, relocalizations;
  bool has_taught_path = false;  // an older RUN.json has none
  std::vector<Pose2> taught;
  std::vector<PlotKey> keys;
  std::vector<PlotFrame> frames;
  std::vector<size_t> switches;                 // frames where I_P moved on to another key image
  std::vector<std::pair<size_t, size_t>> lost;  // [first, end) of each stretch of lost frames
};

Status NotRun(const std::string& where, const std::string& problem) {
  return InvalidArgument("not a RUN.json: " + where + ": " + problem);
}

// [x, y, theta] as numbers, else nullopt.
std::optional<Pose2> PoseOf(const json& v) {
  if (!v.is_array() || v.size() != 3 || !v[0].is_number() || !v[1].is_number() ||
      !v[2].is_number()) {
    return std::nullopt;
  }
  return Pose2{v[0].get<double>(), v[1].get<double>(), v[2].get<double>()};
}

// Reads the fields of one JSON object; the first missing or mistyped field is the status, and
// the fields read after it are left at their defaults.
class Fields {
 public:
  Fields(const json& object, std::string where) : object_(object), where_(std::move(where)) {}

  const Status& status() const { return status_; }

  std::optional<double> Number(const char* key, bool optional = false) {
    const json* v = Find(key, optional);
    if (v && !v->is_number()) Fail(key, "expected a number", *v);
    return v && status_.ok() ? std::optional<double>(v->get<double>()) : std::nullopt;
  }
  std::optional<int64_t> Integer(const char* key, bool optional = false) {
    const json* v = Find(key, optional);
    if (v && !v->is_number_integer()) Fail(key, "expected an integer", *v);
    return v && status_.ok() ? std::optional<int64_t>(v->get<int64_t>()) : std::nullopt;
  }
  std::string String(const char* key, bool optional = false) {
    const json* v = Find(key, optional);
    if (v && !v->is_string()) Fail(key, "expected a string", *v);
    return v && status_.ok() ? v->get<std::string>() : std::string();
  }
  std::optional<bool> Bool(const char* key, bool optional = false) {
    const json* v = Find(key, optional);
    if (v && !v->is_boolean()) Fail(key, "expected true or false", *v);
    return v && status_.ok() ? std::optional<bool>(v->get<bool>()) : std::nullopt;
  }
  Pose2 Pose(const char* key) {
    const json* v = Find(key, false);
    const std::optional<Pose2> pose = v ? PoseOf(*v) : std::nullopt;
    if (v && !pose) Fail(key, "expected [x, y, theta] (numbers)", *v);
    return pose.value_or(Pose2{});
  }
  // nullptr when absent, mistyped or after an earlier error.
  const json* Array(const char* key, bool optional = false) {
    const json* v = Find(key, optional);
    if (v && !v->is_array()) Fail(key, "expected an array", *v);
    return status_.ok() ? v : nullptr;
  }
  const json* Object(const char* key, bool optional = false) {
    const json* v = Find(key, optional);
    if (v && !v->is_object()) Fail(key, "expected an object", *v);
    return status_.ok() ? v : nullptr;
  }

 private:
  // nullptr when absent or null (an error unless optional) or after an earlier error.
  const json* Find(const char* key, bool optional) {
    if (!status_.ok()) return nullptr;
    const auto it = object_.find(key);
    if (it != object_.end() && !it->is_null()) return &*it;
    if (!optional) status_ = NotRun(where_ + "." + key, "missing");
    return nullptr;
  }
  void Fail(const char* key, const std::string& expected, const json& got) {
    if (status_.ok()) status_ = NotRun(where_ + "." + key, expected + ", not " + got.type_name());
  }

  const json& object_;
  std::string where_;
  Status status_;
};

std::string Indexed(const char* array, size_t i) {
  return std::string(array) + "[" + std::to_string(i) + "]";
}

Status ParseSummary(const json& s, PlotRun* r) {
  Fields f(s, "summary");
  r->features = f.String("features");
  r->world = f.String("world", true);
  r->route = f.String("route", true);
  r->law = f.String("law", true);
  r->failure = f.String("failure", true);
  r->success = f.Bool("success", true);
  r->end_error_m = f.Number("end_error_m", true);
  r->distance_m = f.Number("distance_m", true);
  r->key_switches = f.Integer("key_switches", true);
  r->relocalizations = f.Integer("relocalizations", true);
  const json* lateral = f.Object("lateral_error_m", true);
  const json* taught = f.Array("taught_path", true);
  const json* keys = f.Array("key_places", true);
  VMAP_RETURN_IF_ERROR(f.status());
  const StatusOr<KeyFamily> family = ParseKeyFamily(r->features);
  if (!family.ok())
    return NotRun("summary.features", "unknown feature family '" + r->features + "'");
  r->goal_m = LateralGoalM(*family);
  if (lateral) {
    Fields l(*lateral, "summary.lateral_error_m");
    r->lateral_p95_m = l.Number("p95");
    r->lateral_max_m = l.Number("max", true);
    VMAP_RETURN_IF_ERROR(l.status());
  }
  if (taught) {
    r->has_taught_path = true;
    for (size_t i = 0; i < taught->size(); ++i) {
      const std::optional<Pose2> pose = PoseOf((*taught)[i]);
      if (!pose)
        return NotRun(Indexed("summary.taught_path", i), "expected [x, y, theta] (numbers)");
      r->taught.push_back(*pose);
    }
  }
  if (keys) {
    for (size_t i = 0; i < keys->size(); ++i) {
      const std::string where = Indexed("summary.key_places", i);
      if (!(*keys)[i].is_object()) return NotRun(where, "expected an object {index, id, truth}");
      Fields k((*keys)[i], where);
      PlotKey key;
      key.index = k.Integer("index").value_or(0);
      key.id = k.Integer("id").value_or(-1);
      key.truth = k.Pose("truth");
      VMAP_RETURN_IF_ERROR(k.status());
      r->keys.push_back(key);
    }
  }
  return Status::Ok();
}

Status ParseFrames(const json& frames, PlotRun* r) {
  r->frames.reserve(frames.size());
  for (size_t i = 0; i < frames.size(); ++i) {
    const std::string where = Indexed("frames", i);
    if (!frames[i].is_object()) return NotRun(where, "expected an object");
    Fields f(frames[i], where);
    PlotFrame p;
    p.t = f.Number("t").value_or(0.0);
    p.truth = f.Pose("truth");
    const std::string state = f.String("state");
    p.lost = state == "lost" || state == "failed";
    p.prev_key = f.Integer("prev_key").value_or(-1);
    p.lateral_m = f.Number("lateral_error_m").value_or(0.0);
    VMAP_RETURN_IF_ERROR(f.status());
    if (!r->frames.empty() && p.prev_key >= 0 && r->frames.back().prev_key >= 0 &&
        p.prev_key != r->frames.back().prev_key) {
      r->switches.push_back(i);
    }
    if (p.lost && (r->lost.empty() || r->lost.back().second != i)) r->lost.push_back({i, i});
    if (p.lost) r->lost.back().second = i + 1;
    r->frames.push_back(std::move(p));
  }
  return Status::Ok();
}

StatusOr<PlotRun> ParseRun(const json& run) {
  // What `navd run --report` writes: {"summary": {...}, "frames": [...]}.
  if (!run.is_object())
    return NotRun("the document", std::string("expected an object, not ") + run.type_name());
  const auto summary = run.find("summary");
  if (summary == run.end() || !summary->is_object()) {
    return NotRun("\"summary\"", "missing or not an object (the run's summary)");
  }
  const auto frames = run.find("frames");
  if (frames == run.end() || !frames->is_array()) {
    return NotRun("\"frames\"", "missing or not an array (navd run --report writes every frame)");
  }
  PlotRun r;
  VMAP_RETURN_IF_ERROR(ParseSummary(*summary, &r));
  VMAP_RETURN_IF_ERROR(ParseFrames(*frames, &r));
  std::vector<double> lateral;
  for (const auto& f : r.frames) lateral.push_back(f.lateral_m);
  const Stats stats = ComputeStats(lateral);
  if (!r.lateral_p95_m) r.lateral_p95_m = stats.p95;
  if (!r.lateral_max_m) r.lateral_max_m = stats.max;
  return r;
}

// ---------------------------------------------------------------------------------------------
// Drawing surfaces: the layout draws once, on an SVG document or an OpenCV image.

struct Rgb {
  int r = 0, g = 0, b = 0;
};

constexpr Rgb kBlack{20, 20, 20};
constexpr Rgb kGridGrey{225, 225, 225};
constexpr Rgb kAxisGrey{120, 120, 120};
constexpr Rgb kTaughtGrey{170, 170, 170};
constexpr Rgb kKeyGrey{70, 70, 70};
constexpr Rgb kDriven{31, 100, 200};  // localized
constexpr Rgb kLost{240, 120, 20};    // lost or failed
constexpr Rgb kSwitch{200, 30, 160};
constexpr Rgb kStart{30, 150, 60};
constexpr Rgb kFailRed{210, 30, 30};
constexpr Rgb kGoal{210, 30, 30};

enum class Anchor { kStart, kMiddle, kEnd };

class Canvas {
 public:
  virtual ~Canvas() = default;
  // `cls` names what the element shows (the SVG class attribute); the PNG ignores it.
  virtual void Polyline(const std::vector<cv::Point2d>& points, Rgb color, double width,
                        const char* cls, bool dashed = false) = 0;
  virtual void Disc(cv::Point2d centre, double radius, Rgb fill, const char* cls,
                    const std::string& tip = {}) = 0;
  virtual void Box(const cv::Rect2d& box, Rgb fill, double opacity, const char* cls) = 0;
  // `at` is on the baseline; `size` the font size in pixels.
  virtual void Text(cv::Point2d at, const std::string& text, double size, Rgb color,
                    Anchor anchor = Anchor::kStart, bool bold = false) = 0;

  void Line(cv::Point2d a, cv::Point2d b, Rgb color, double width, const char* cls,
            bool dashed = false) {
    Polyline({a, b}, color, width, cls, dashed);
  }
  void Frame(const cv::Rect2d& r, Rgb color) {
    Polyline({r.tl(), {r.x + r.width, r.y}, r.br(), {r.x, r.y + r.height}, r.tl()}, color, 1,
             "frame");
  }
};

std::string Format(const char* format, double a) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, a);
  return buf;
}

std::string SvgEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string SvgColor(Rgb c) {
  char buf[8];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", c.r & 255, c.g & 255, c.b & 255);
  return buf;
}

class SvgCanvas final : public Canvas {
 public:
  SvgCanvas() {
    out_ =
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" "
        "width=\"" +
        std::to_string(kRunPlotWidth) + "\" height=\"" + std::to_string(kRunPlotHeight) +
        "\" viewBox=\"0 0 " + std::to_string(kRunPlotWidth) + " " + std::to_string(kRunPlotHeight) +
        "\" font-family=\"Helvetica, Arial, sans-serif\">\n<rect width=\"100%\" height=\"100%\" "
        "fill=\"#ffffff\"/>\n";
  }
  std::string Finish() { return out_ + "</svg>\n"; }

  void Polyline(const std::vector<cv::Point2d>& points, Rgb color, double width, const char* cls,
                bool dashed) override {
    out_ += "<polyline class=\"" + std::string(cls) + "\" points=\"";
    for (size_t i = 0; i < points.size(); ++i) {
      if (i) out_ += ' ';
      out_ += Format("%.1f", points[i].x) + "," + Format("%.1f", points[i].y);
    }
    out_ += "\" fill=\"none\" stroke=\"" + SvgColor(color) + "\" stroke-width=\"" +
            Format("%g", width) + "\" stroke-linejoin=\"round\" stroke-linecap=\"round\"";
    if (dashed) out_ += " stroke-dasharray=\"7 5\"";
    out_ += "/>\n";
  }
  void Disc(cv::Point2d c, double radius, Rgb fill, const char* cls,
            const std::string& tip) override {
    out_ += "<circle class=\"" + std::string(cls) + "\" cx=\"" + Format("%.1f", c.x) + "\" cy=\"" +
            Format("%.1f", c.y) + "\" r=\"" + Format("%g", radius) + "\" fill=\"" + SvgColor(fill) +
            "\"";
    out_ += tip.empty() ? "/>\n" : "><title>" + SvgEscape(tip) + "</title></circle>\n";
  }
  void Box(const cv::Rect2d& b, Rgb fill, double opacity, const char* cls) override {
    out_ += "<rect class=\"" + std::string(cls) + "\" x=\"" + Format("%.1f", b.x) + "\" y=\"" +
            Format("%.1f", b.y) + "\" width=\"" + Format("%.1f", b.width) + "\" height=\"" +
            Format("%.1f", b.height) + "\" fill=\"" + SvgColor(fill) + "\" fill-opacity=\"" +
            Format("%g", opacity) + "\"/>\n";
  }
  void Text(cv::Point2d at, const std::string& text, double size, Rgb color, Anchor anchor,
            bool bold) override {
    const char* a = anchor == Anchor::kStart    ? "start"
                    : anchor == Anchor::kMiddle ? "middle"
                                                : "end";
    out_ += "<text x=\"" + Format("%.1f", at.x) + "\" y=\"" + Format("%.1f", at.y) +
            "\" font-size=\"" + Format("%g", size) + "\" fill=\"" + SvgColor(color) +
            "\" text-anchor=\"" + a + "\"" + (bold ? " font-weight=\"bold\"" : "") + ">" +
            SvgEscape(text) + "</text>\n";
  }

 private:
  std::string out_;
};

class MatCanvas final : public Canvas {
 public:
  MatCanvas() : image_(kRunPlotHeight, kRunPlotWidth, CV_8UC3, cv::Scalar(255, 255, 255)) {}
  const cv::Mat& image() const { return image_; }

  void Polyline(const std::vector<cv::Point2d>& points, Rgb color, double width, const char*,
                bool dashed) override {
    if (points.size() < 2) return;
    if (!dashed) {
      std::vector<cv::Point> fixed;
      fixed.reserve(points.size());
      for (const auto& p : points) fixed.push_back(ToFixedPoint(p));
      cv::polylines(image_, fixed, false, Bgr(color), Thickness(width), cv::LINE_AA, kShift);
      return;
    }
    constexpr double kOn = 7.0, kPeriod = 12.0;  // px, as the SVG's dash array
    double phase = 0.0;
    for (size_t i = 1; i < points.size(); ++i) {
      const cv::Point2d d = points[i] - points[i - 1];
      const double len = std::hypot(d.x, d.y);
      for (double s = 0.0; s < len;) {
        const double in_period = std::fmod(phase + s, kPeriod);
        const double run =
            std::min(len - s, in_period < kOn ? kOn - in_period : kPeriod - in_period);
        if (in_period < kOn) {
          cv::line(image_, ToFixedPoint(points[i - 1] + d * (s / len)),
                   ToFixedPoint(points[i - 1] + d * ((s + run) / len)), Bgr(color),
                   Thickness(width), cv::LINE_AA, kShift);
        }
        s += run;
      }
      phase += len;
    }
  }
  void Disc(cv::Point2d c, double radius, Rgb fill, const char*, const std::string&) override {
    cv::circle(image_, ToFixedPoint(c), int(std::lround(radius * (1 << kShift))), Bgr(fill),
               cv::FILLED, cv::LINE_AA, kShift);
  }
  void Box(const cv::Rect2d& b, Rgb fill, double opacity, const char*) override {
    const cv::Rect r = cv::Rect(int(std::floor(b.x)), int(std::floor(b.y)), int(std::ceil(b.width)),
                                int(std::ceil(b.height))) &
                       cv::Rect(0, 0, image_.cols, image_.rows);
    if (r.empty()) return;
    cv::Mat roi = image_(r);
    const cv::Mat colour(roi.size(), roi.type(), Bgr(fill));
    cv::addWeighted(colour, opacity, roi, 1.0 - opacity, 0.0, roi);
  }
  void Text(cv::Point2d at, const std::string& text, double size, Rgb color, Anchor anchor,
            bool bold) override {
    const double scale = size / 30.0;  // Hershey simplex: capitals about 22 px high at scale 1
    const int thickness = bold && size >= 18 ? 2 : 1;  // a thicker small Hershey font blots
    int baseline = 0;
    const cv::Size extent =
        cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, scale, thickness, &baseline);
    double x = at.x;
    if (anchor == Anchor::kMiddle) x -= extent.width / 2.0;
    if (anchor == Anchor::kEnd) x -= extent.width;
    cv::putText(image_, text, cv::Point(int(std::lround(x)), int(std::lround(at.y))),
                cv::FONT_HERSHEY_SIMPLEX, scale, Bgr(color), thickness, cv::LINE_AA);
  }

 private:
  static constexpr int kShift = 4;  // sub-pixel bits of the drawing calls
  static cv::Point ToFixedPoint(cv::Point2d p) {
    return {int(std::lround(p.x * (1 << kShift))), int(std::lround(p.y * (1 << kShift)))};
  }
  static cv::Scalar Bgr(Rgb c) { return cv::Scalar(c.b, c.g, c.r); }
  static int Thickness(double width) { return std::max(1, int(std::lround(width))); }

  cv::Mat image_;
};

// ---------------------------------------------------------------------------------------------
// Layout (pixels).

const cv::Rect2d kPlanBox(70, 92, 890, 548);
constexpr double kLegendX = 985;
const cv::Rect2d kErrorBox(70, 690, 1110, 160);

// The smallest of 1, 2, 5 x 10^k at least `x` (> 0).
double NiceStep(double x) {
  const double p = std::pow(10.0, std::floor(std::log10(x)));
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    if (m * p >= x * (1 - 1e-9)) return m * p;
  }
  return 10 * p;
}

// Digits after the decimal point that show multiples of `step`.
int Decimals(double step) { return std::max(0, int(-std::floor(std::log10(step) + 1e-9))); }

std::string Decimal(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return std::string(buf) == "-0" ? "0" : buf;
}

// World (m, y up) to the plan box (pixels, y down) with equal scales, the whole box covered.
struct PlanView {
  double scale = 1.0;         // pixels per metre
  double x0 = 0.0, y1 = 0.0;  // the world x at the box's left edge, y at its top
  cv::Point2d operator()(const Pose2& p) const {
    return {kPlanBox.x + (p.x - x0) * scale, kPlanBox.y + (y1 - p.y) * scale};
  }
  double x1() const { return x0 + kPlanBox.width / scale; }
  double y0() const { return y1 - kPlanBox.height / scale; }
};

PlanView FitPlan(const PlotRun& r) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  double lo_x = kInf, hi_x = -kInf, lo_y = kInf, hi_y = -kInf;
  auto extend = [&](const Pose2& p) {
    lo_x = std::min(lo_x, p.x);
    hi_x = std::max(hi_x, p.x);
    lo_y = std::min(lo_y, p.y);
    hi_y = std::max(hi_y, p.y);
  };
  for (const auto& p : r.taught) extend(p);
  for (const auto& k : r.keys) extend(k.truth);
  for (const auto& f : r.frames) extend(f.truth);
  if (!std::isfinite(lo_x)) {  // nothing to show: a square metre around the origin
    lo_x = lo_y = -0.5;
    hi_x = hi_y = 0.5;
  }
  constexpr double kMarginM = 0.4;
  const double w = std::max(hi_x - lo_x, 1.0) + 2 * kMarginM,
               h = std::max(hi_y - lo_y, 1.0) + 2 * kMarginM;
  PlanView v;
  v.scale = std::min(kPlanBox.width / w, kPlanBox.height / h);
  v.x0 = 0.5 * (lo_x + hi_x) - 0.5 * kPlanBox.width / v.scale;
  v.y1 = 0.5 * (lo_y + hi_y) + 0.5 * kPlanBox.height / v.scale;
  return v;
}

std::vector<cv::Point2d> PlanPoints(const PlanView& v, const std::vector<Pose2>& poses) {
  std::vector<cv::Point2d> out;
  out.reserve(poses.size());
  for (const auto& p : poses) out.push_back(v(p));
  return out;
}

// The metres grid of the plan, labelled on its left and bottom edges. Returns the step (m).
double DrawPlanGrid(const PlanView& v, Canvas& c) {
  const double step = NiceStep(90.0 / v.scale);  // lines at least 90 px apart
  const int digits = Decimals(step);
  for (double x = std::ceil(v.x0 / step) * step; x <= v.x1(); x += step) {
    const double px = v({x, 0, 0}).x;
    c.Line({px, kPlanBox.y}, {px, kPlanBox.y + kPlanBox.height}, kGridGrey, 1, "grid");
    c.Text({px, kPlanBox.y + kPlanBox.height + 16}, Decimal(x, digits), 12, kAxisGrey,
           Anchor::kMiddle);
  }
  for (double y = std::ceil(v.y0() / step) * step; y <= v.y1; y += step) {
    const double py = v({0, y, 0}).y;
    c.Line({kPlanBox.x, py}, {kPlanBox.x + kPlanBox.width, py}, kGridGrey, 1, "grid");
    c.Text({kPlanBox.x - 6, py + 4}, Decimal(y, digits), 12, kAxisGrey, Anchor::kEnd);
  }
  c.Text({kPlanBox.x + kPlanBox.width, kPlanBox.y + kPlanBox.height + 32}, "x, m (world)", 12,
         kAxisGrey, Anchor::kEnd);
  c.Frame(kPlanBox, kAxisGrey);
  return step;
}

// Unit vector to the left of a heading, in pixels (y down).
cv::Point2d LeftOf(double theta) { return {-std::sin(theta), -std::cos(theta)}; }

void DrawKeys(const PlanView& v, const PlotRun& r, Canvas& c) {
  const size_t every = std::max<size_t>(1, (r.keys.size() + 14) / 15);  // about 15 labels
  for (size_t i = 0; i < r.keys.size(); ++i) {
    const PlotKey& k = r.keys[i];
    const cv::Point2d p = v(k.truth);
    c.Disc(
        p, 3.0, kKeyGrey, "key",
        "key image " + std::to_string(k.id) + " (route position " + std::to_string(k.index) + ")");
    if (i % every == 0 || i + 1 == r.keys.size()) {
      c.Text(p + 14.0 * LeftOf(k.truth.theta) + cv::Point2d(0, 4), std::to_string(k.index), 11,
             kKeyGrey, Anchor::kMiddle);
    }
  }
}

void DrawDriven(const PlanView& v, const PlotRun& r, Canvas& c) {
  std::vector<Pose2> driven;
  for (const auto& f : r.frames) driven.push_back(f.truth);
  if (driven.size() >= 2) c.Polyline(PlanPoints(v, driven), kDriven, 2, "driven");
  // Lost stretches over it, from the last localized frame on.
  for (const auto& [i, j] : r.lost) {
    std::vector<Pose2> stretch(driven.begin() + std::ptrdiff_t(i > 0 ? i - 1 : i),
                               driven.begin() + std::ptrdiff_t(j));
    if (stretch.size() == 1) stretch.push_back(stretch.front());
    c.Polyline(PlanPoints(v, stretch), kLost, 4, "driven-lost");
  }
  for (size_t i : r.switches) {
    const PlotFrame& f = r.frames[i];
    const cv::Point2d p = v(f.truth), n = LeftOf(f.truth.theta);
    c.Line(p - 7.0 * n, p + 7.0 * n, kSwitch, 1.5, "switch");
  }
}

void DrawEnds(const PlanView& v, const PlotRun& r, Canvas& c) {
  if (r.frames.empty()) return;
  const Pose2& start = r.frames.front().truth;
  const cv::Point2d s = v(start);
  c.Disc(s, 6.5, kStart, "start", "start at t = " + Format("%.1f", r.frames.front().t) + " s");
  c.Text(s - 16.0 * LeftOf(start.theta) + cv::Point2d(0, 4), "start", 13, kStart, Anchor::kMiddle,
         true);
  const Pose2& end = r.frames.back().truth;
  const cv::Point2d e = v(end);
  const bool failed = r.success.has_value() && !*r.success;
  if (failed) {
    c.Line(e + cv::Point2d(-7, -7), e + cv::Point2d(7, 7), kFailRed, 3, "end");
    c.Line(e + cv::Point2d(-7, 7), e + cv::Point2d(7, -7), kFailRed, 3, "end");
  } else {
    c.Disc(e, 6.5, kBlack, "end");
  }
  c.Text(e - 18.0 * LeftOf(end.theta) + cv::Point2d(0, 4), failed ? "failed here" : "end", 13,
         failed ? kFailRed : kBlack, Anchor::kMiddle, true);
}

void DrawLegend(const PlotRun& r, double grid_m, Canvas& c) {
  double y = kPlanBox.y + 12;
  const double x = kLegendX, text_x = kLegendX + 42;
  auto row = [&](const std::string& label) {
    c.Text({text_x, y + 4}, label, 13, kBlack);
    y += 24;
  };
  c.Line({x, y}, {x + 32, y}, kTaughtGrey, 4, "legend");
  row(r.has_taught_path ? "taught path (truth)" : "taught path: not in file");
  c.Disc({x + 16, y}, 3.0, kKeyGrey, "legend");
  row("key image (route pos.)");
  c.Line({x, y}, {x + 32, y}, kDriven, 2, "legend");
  row("driven, localized");
  c.Line({x, y}, {x + 32, y}, kLost, 4, "legend");
  row("driven, lost");
  c.Line({x + 16, y - 8}, {x + 16, y + 8}, kSwitch, 2, "legend");
  row("key switch (I_P on)");
  c.Disc({x + 16, y}, 6.5, kStart, "legend");
  row("start");
  c.Disc({x + 16, y}, 6.5, kBlack, "legend");
  row("end (stopped)");
  c.Line({x + 9, y - 7}, {x + 23, y + 7}, kFailRed, 3, "legend");
  c.Line({x + 9, y + 7}, {x + 23, y - 7}, kFailRed, 3, "legend");
  row("end of a failed run");
  y += 8;
  c.Text({x, y}, "grid " + Decimal(grid_m, Decimals(grid_m)) + " m (world x, y)", 13, kAxisGrey);
  y += 30;
  auto stat = [&](const std::string& text) {
    c.Text({x, y}, text, 13, kBlack);
    y += 20;
  };
  stat("frames: " + std::to_string(r.frames.size()));
  if (!r.frames.empty())
    stat("time: " + Format("%.1f", r.frames.back().t - r.frames.front().t) + " s");
  if (r.distance_m) stat("driven: " + Format("%.2f", *r.distance_m) + " m");
  if (r.end_error_m) stat("end error: " + Format("%.2f", *r.end_error_m) + " m");
  stat("key switches: " + std::to_string(r.key_switches.value_or(int64_t(r.switches.size()))));
  if (r.relocalizations) stat("relocalizations: " + std::to_string(*r.relocalizations));
  int64_t lost = 0;
  for (const auto& f : r.frames) lost += f.lost;
  stat("lost frames: " + std::to_string(lost));
}

void DrawPlan(const PlotRun& r, Canvas& c) {
  const PlanView v = FitPlan(r);
  const double grid_m = DrawPlanGrid(v, c);
  if (r.taught.size() >= 2) c.Polyline(PlanPoints(v, r.taught), kTaughtGrey, 5, "taught");
  DrawKeys(v, r, c);
  DrawDriven(v, r, c);
  DrawEnds(v, r, c);
  DrawLegend(r, grid_m, c);
}

// The error panel's scales: time (s) across, the lateral error (cm) up from 0 to top_cm. The
// scale stops at kErrorCapGoals goals so that the goal stays readable when the robot went far
// off (the plan shows how far); the curve is clipped there.
constexpr double kErrorCapGoals = 8.0;

struct ErrorView {
  double t0 = 0.0, t1 = 1.0;
  double top_cm = 10.0, step_cm = 2.0;
  double max_cm = 0.0;  // of the run
  cv::Point2d operator()(double t, double cm) const {
    const cv::Rect2d& b = kErrorBox;
    return {b.x + (t - t0) / (t1 - t0) * b.width,
            b.y + b.height - std::min(cm, top_cm) / top_cm * b.height};
  }
  bool clipped() const { return max_cm > top_cm; }
};

ErrorView FitErrorPanel(const PlotRun& r) {
  ErrorView v;
  if (!r.frames.empty()) v.t0 = r.frames.front().t;
  v.t1 = std::max(r.frames.empty() ? 1.0 : r.frames.back().t, v.t0 + 1.0);
  for (const auto& f : r.frames) v.max_cm = std::max(v.max_cm, 100.0 * f.lateral_m);
  const double goal_cm = 100.0 * r.goal_m;
  const double range_cm =
      std::min(std::max(2.0 * goal_cm, 1.05 * v.max_cm), kErrorCapGoals * goal_cm);
  v.step_cm = NiceStep(range_cm / 5.0);
  v.top_cm = v.step_cm * std::ceil(range_cm / v.step_cm - 1e-9);
  return v;
}

void DrawErrorAxes(const ErrorView& v, Canvas& c) {
  const cv::Rect2d& b = kErrorBox;
  const int y_digits = Decimals(v.step_cm);
  for (double cm = 0.0; cm <= v.top_cm + 1e-9; cm += v.step_cm) {
    const double y = v(v.t0, cm).y;
    if (cm > 0) c.Line({b.x, y}, {b.x + b.width, y}, kGridGrey, 1, "grid");
    c.Text({b.x - 6, y + 4}, Decimal(cm, y_digits), 12, kAxisGrey, Anchor::kEnd);
  }
  const double t_step = NiceStep((v.t1 - v.t0) / 12.0);
  for (double t = std::ceil(v.t0 / t_step) * t_step; t <= v.t1 + 1e-9; t += t_step) {
    const double x = v(t, 0).x;
    c.Line({x, b.y + b.height}, {x, b.y + b.height + 4}, kAxisGrey, 1, "axis");
    c.Text({x, b.y + b.height + 18}, Decimal(t, Decimals(t_step)), 12, kAxisGrey, Anchor::kMiddle);
  }
  c.Text({b.x + b.width, b.y + b.height + 36}, "time, s", 12, kAxisGrey, Anchor::kEnd);
}

// The lateral error (cm) over time, lost periods shaded, key switches ticked at the bottom.
void DrawErrorPanel(const PlotRun& r, Canvas& c) {
  const cv::Rect2d& b = kErrorBox;
  const ErrorView v = FitErrorPanel(r);
  c.Text({b.x, b.y - 10}, "lateral error to the taught path, cm", 15, kBlack);
  for (const auto& [i, j] : r.lost) {  // each lost frame's period lasts until the next frame
    const double from = v(r.frames[i].t, 0).x;
    const double to = v(r.frames[j < r.frames.size() ? j : j - 1].t, 0).x;
    c.Box(cv::Rect2d(from, b.y, std::max(1.0, to - from), b.height), kLost, 0.25, "lost");
  }
  DrawErrorAxes(v, c);
  const double goal_cm = 100.0 * r.goal_m;
  c.Line(v(v.t0, goal_cm), v(v.t1, goal_cm), kGoal, 1.5, "goal", true);
  c.Text(v(v.t1, goal_cm) + cv::Point2d(-4, -5),
         "goal " + Decimal(goal_cm, 0) + " cm (" + r.features + ")", 12, kGoal, Anchor::kEnd);
  for (size_t i : r.switches) {
    const double x = v(r.frames[i].t, 0).x;
    c.Line({x, b.y + b.height}, {x, b.y + b.height - 9}, kSwitch, 1.5, "switch-tick");
  }
  std::vector<cv::Point2d> curve;
  curve.reserve(r.frames.size());
  for (const auto& f : r.frames) curve.push_back(v(f.t, 100.0 * f.lateral_m));
  if (curve.size() >= 2) c.Polyline(curve, kDriven, 1.5, "lateral");
  if (v.clipped()) {
    c.Text({b.x + b.width - 6, b.y + 16},
           "clipped at " + Decimal(v.top_cm, Decimals(v.step_cm)) + " cm (max " +
               Format("%.1f", v.max_cm) + " cm)",
           12, kFailRed, Anchor::kEnd);
  }
  c.Frame(b, kAxisGrey);
}

void DrawTitle(const PlotRun& r, Canvas& c) {
  const auto or_unknown = [](const std::string& s) { return s.empty() ? std::string("?") : s; };
  const std::string title = or_unknown(r.world) + " / route " + or_unknown(r.route) + ": " +
                            r.features + (r.law.empty() || r.features != "lines+points" ? "" : ", " + r.law);
  const bool failed = r.success.has_value() && !*r.success;
  c.Text({20, 30}, title, 21, kBlack, Anchor::kStart, true);
  const std::string verdict = !r.success ? "" : *r.success ? "SUCCESS" : "FAILED";
  c.Text({kRunPlotWidth - 20.0, 30}, verdict, 21, failed ? kFailRed : kStart, Anchor::kEnd, true);
  const double p95 = r.lateral_p95_m.value_or(0.0), max = r.lateral_max_m.value_or(0.0);
  const bool within = p95 <= r.goal_m;
  c.Text({20, 54},
         "lateral error p95 " + Format("%.1f", 100 * p95) + " cm, max " +
             Format("%.1f", 100 * max) + " cm (goal " + Decimal(100 * r.goal_m, 0) +
             " cm: " + (within ? "within" : "over") + ")",
         15, within ? kBlack : kFailRed);
  if (!r.failure.empty()) {
    std::string failure = r.failure;
    if (failure.size() > 130) failure = failure.substr(0, 127) + "...";
    c.Text({20, 76}, "failure: " + failure, 15, kFailRed, Anchor::kStart, true);
  }
}

void DrawRun(const PlotRun& r, Canvas& c) {
  DrawTitle(r, c);
  DrawPlan(r, c);
  DrawErrorPanel(r, c);
}

std::string LowerExtension(const fs::path& p) {
  std::string ext = p.extension().string();
  for (char& ch : ext) ch = char(std::tolower(static_cast<unsigned char>(ch)));
  return ext;
}

}  // namespace

StatusOr<nlohmann::json> ReadRunJson(const fs::path& file) {
  VMAP_ASSIGN_OR_RETURN(std::string bytes, ReadFileBytes(file));
  json run = json::parse(bytes, nullptr, /*allow_exceptions=*/false);
  if (run.is_discarded())
    return InvalidArgument(file.string() + ": not JSON (expected a RUN.json of navd run --report)");
  const StatusOr<PlotRun> parsed = ParseRun(run);
  if (!parsed.ok()) return parsed.status().WithContext(file.string());
  return run;
}

StatusOr<std::string> RunPlotSvg(const nlohmann::json& run) {
  VMAP_ASSIGN_OR_RETURN(const PlotRun r, ParseRun(run));
  SvgCanvas svg;
  DrawRun(r, svg);
  return svg.Finish();
}

Status WriteRunPlot(const nlohmann::json& run, const fs::path& out) {
  const std::string ext = LowerExtension(out);
  if (ext != ".svg" && ext != ".png") {
    const std::string type = ext.empty() ? "no picture type" : "unknown picture type '" + ext + "'";
    return InvalidArgument(out.string() + ": " + type + " (the name must end in .svg or .png)");
  }
  std::string bytes;
  if (ext == ".svg") {
    VMAP_ASSIGN_OR_RETURN(bytes, RunPlotSvg(run));
  } else {
    VMAP_ASSIGN_OR_RETURN(const PlotRun r, ParseRun(run));
    MatCanvas png;
    DrawRun(r, png);
    VMAP_ASSIGN_OR_RETURN(bytes, EncodePng(png.image()));
  }
  const Status written = WriteFileAtomic(out, bytes);
  if (!written.ok()) return IoError(out.string() + ": cannot write the plot: " + written.message());
  return Status::Ok();
}

}  // namespace vmap::navsim
