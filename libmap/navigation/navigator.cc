#include "libmap/navigation/navigator.h"

#include <chrono>
#include <cmath>

#include "libmap/navigation/edge_place.h"
#include "libmap/navigation/key_switcher.h"
#include "libmap/navigation/route_progress.h"
#include "libmap/navigation/servo_controller.h"
#include "libmap/navigation/taught_path.h"
#include "libmap/navigation/view_measure.h"

namespace vmap {

const char* NavStateName(NavState s) {
  switch (s) {
    case NavState::kLocalized: return "localized";
    case NavState::kLost: return "lost";
    case NavState::kEnd: return "end";
    case NavState::kFailed: return "failed";
  }
  return "?";
}

namespace {

using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

}  // namespace

// The components of one run and the state only the orchestration needs.
struct Navigator::Impl {
  const NavRoute& route;
  const NavigatorOptions& o;
  const NavProfile& profile;
  std::unique_ptr<LineDetector> detector;  // lines families
  TaughtPath path;
  Localizer localizer;
  std::unique_ptr<ViewMeasurer> measurer;
  EdgePlace place;
  KeySwitcher switcher;
  RouteProgress progress;
  ServoController servo;

  NavState state = NavState::kLocalized;
  bool started = false;
  std::optional<double> last_t;
  std::optional<Pose2> last_odometry;
  std::string reason;
  Clock::time_point frame_start;  // when the current Step began (NavStep::ms)
  int switches = 0;
  int relocalizations = 0;
  std::optional<InitialLocalization> first;

  Impl(const NavRoute& r, const NavigatorOptions& options)
      : route(r),
        o(options),
        profile(options.tuning.Profile(r.family, options.settings.law)),
        path(r),
        localizer(r, options.tuning),
        measurer(MakeViewMeasurer(r, options)),
        place(path, profile, options.tuning.place, r.family == KeyFamily::kMi),
        switcher(path, options.tuning.switching, profile, r.family),
        progress(r, options.tuning),
        servo(path, options, profile, r.family) {
    if (r.family != KeyFamily::kMi) detector = std::make_unique<LineDetector>();
  }

  int n_keys() const { return int(route.keys.size()); }
  int prev() const { return place.prev(); }

  // Enters the pair (I_P, I_N) = (p, p + 1): by a switch, or by a localization or a move.
  void Enter(int p, bool by_switch) {
    place.Enter(p, by_switch);
    switcher.Entered(by_switch);
    progress.Entered(p, by_switch);
    measurer->Keep(p);
  }

  // A step that only reports the state (final states, waiting to localize).
  NavStep Stopped(NavState st, int p, const std::string& why) const {
    NavStep out;
    out.state = st;
    out.prev = p;
    out.next = p + 1;
    out.reason = why;
    return out;
  }

  // Stops the robot: a final state (kEnd, kFailed) or kLost, with the reason.
  NavStep Stop(NavStep& out, NavState st, const std::string& why) {
    if (st != NavState::kLost) {
      state = st;
      reason = why;
    }
    out.state = st;
    out.reason = why;
    out.v = out.omega = 0;
    servo.Stop();
    out.ms = MsSince(frame_start);
    return out;
  }

  // Not localized yet (first frame) or lost: initial localization, retried on every frame for
  // relocalize_seconds (the robot has not moved yet, or stands still since it was lost: a person
  // in front of the camera, a light coming on). False when `out` is this frame's step (waiting,
  // or failed).
  bool Localize(const NavFrame& c, double t, NavStep& out) {
    if (started && state != NavState::kLost) return true;
    const bool first_frame = !started;
    InitialLocalization loc = first_frame ? localizer.Localize(c) : localizer.Localize(c, prev());
    if (first_frame) first = loc;
    if (!loc.ok) {
      const double wait = o.settings.relocalize_seconds;
      if (first_frame) {
        progress.LostAt(t);
        const std::string why = "initial localization failed: best key image " + std::to_string(loc.best) + " scored " +
                                std::to_string(loc.best_score);
        if (t - *progress.lost_since() >= wait) {
          Stop(out, NavState::kFailed, why);
          return false;
        }
        out.state = NavState::kLost;
        out.reason = why + ", retrying";
        out.prev = loc.prev;
        out.next = loc.next;
      } else {
        out.state = NavState::kLost;
        out.prev = prev();
        out.next = prev() + 1;
        if (t - *progress.lost_since() > wait) {
          Stop(out, NavState::kFailed, "lost, and relocalization failed for " + std::to_string(wait) + " s");
          return false;
        }
      }
      out.ms = MsSince(frame_start);
      return false;
    }
    if (!first_frame) ++relocalizations;
    out.relocalized = true;
    started = true;
    state = NavState::kLocalized;
    progress.Relocalized();
    Enter(loc.prev, false);
    return true;
  }

  // The switch decided on this frame, and the catch-up after it: the robot is now place_m past
  // the new I_P; while that exceeds the new edge's length it is past I_N as well. The measurement
  // of this frame stays valid for the law: it was made against the new I_P and I_N as well; the
  // next frame measures against the new I_NN.
  void SwitchOn(const SwitchDecision& d, double travelled, NavStep& out) {
    if (!d.now) return;
    ++switches;
    switcher.Switched(d.rule);
    out.switched = true;
    Enter(prev() + 1, true);
    while (switcher.CatchUp(place, d.rule, travelled)) {
      ++switches;
      Enter(prev() + 1, true);
    }
  }

  // What the step reports of the pair, the place and the measure.
  void Report(const ViewMeasure& m, NavStep& out) const {
    out.prev = prev();
    out.next = prev() + 1;
    out.place_m = place.place_m();
    out.place_known = place.Known();
    out.lines = m.law_lines;
    out.points = m.law_points;
    out.omega_lines = m.omega_lines;
    out.omega_points = m.omega_points;
    out.shared_n = m.two_n;
    out.shared_nn = m.two_nn;
    out.mi_n = m.mi_n;
    out.mi_nn = m.mi_nn;
    out.edge_fraction = m.edge_fraction;
  }
};

Navigator::Navigator(std::shared_ptr<const NavRoute> route, const NavigatorOptions& options)
    : route_(std::move(route)), options_(options), impl_(std::make_unique<Impl>(*route_, options_)) {}

Navigator::~Navigator() = default;

int Navigator::key_switches() const { return impl_->switches; }
int Navigator::relocalizations() const { return impl_->relocalizations; }
const std::optional<InitialLocalization>& Navigator::first_localization() const { return impl_->first; }

StatusOr<std::unique_ptr<Navigator>> Navigator::Create(std::shared_ptr<const NavRoute> route, const NavigatorOptions& options) {
  if (!route) return InvalidArgument("no route");
  if (route->keys.size() < 2) return FailedPrecondition("route '" + route->name + "' has fewer than two key images");
  VMAP_RETURN_IF_ERROR(options.Validate());
  return std::unique_ptr<Navigator>(new Navigator(std::move(route), options));
}

StatusOr<InitialLocalization> Navigator::Localize(const cv::Mat& image) {
  VMAP_ASSIGN_OR_RETURN(auto c, PrepareFrame(*route_, impl_->detector.get(), image));
  return impl_->localizer.Localize(c);
}

Status Navigator::StartAt(int prev) {
  if (prev < 0 || prev + 1 >= int(route_->keys.size())) {
    return InvalidArgument("start key " + std::to_string(prev) + " is not in 0.." + std::to_string(route_->keys.size() - 2));
  }
  impl_->started = true;
  impl_->state = NavState::kLocalized;
  impl_->Enter(prev, false);
  return Status::Ok();
}

StatusOr<NavStep> Navigator::Step(const cv::Mat& image, double t, const std::optional<Pose2>& odometry) {
  Impl& s = *impl_;
  if (s.state == NavState::kEnd || s.state == NavState::kFailed) return s.Stopped(s.state, s.prev(), s.reason);
  const auto t0 = Clock::now();
  VMAP_ASSIGN_OR_RETURN(auto c, PrepareFrame(s.route, s.detector.get(), image));
  s.frame_start = t0;
  const double dt = s.last_t ? t - *s.last_t : 0.0;
  s.last_t = t;
  double travelled = 0;  // odometry since the previous frame
  if (odometry && s.last_odometry) travelled = std::hypot(odometry->x - s.last_odometry->x, odometry->y - s.last_odometry->y);
  if (odometry) s.last_odometry = odometry;
  NavStep out;
  if (!s.Localize(c, t, out)) return out;

  ViewMeasure m = s.measurer->Measure(c, s.prev());
  // The view ran ahead of (I_N, I_NN) (runs without odometry): move on to where it is and measure
  // again there.
  std::optional<int> view_ahead;
  if (s.progress.ViewAheadDue(m, s.prev(), s.last_odometry.has_value())) view_ahead = s.localizer.ScanAhead(c, s.prev());
  if (view_ahead) {
    s.switches += *view_ahead - s.prev();
    out.switched = true;
    s.Enter(*view_ahead, false);
    m = s.measurer->Measure(c, s.prev());
  }
  const SwitchRule criterion = view_ahead ? SwitchRule::kNone : s.switcher.Criterion(m, s.prev());
  out.edge_fraction_measured = m.edge_fraction;
  if (m.edge_fraction) out.edge_fraction_source = s.route.family == KeyFamily::kMi ? "zoom" : m.place_by_lines ? "lines" : "corners";
  s.place.Advance(travelled);
  m.edge_fraction = s.place.Update(m.edge_fraction, m.place_by_lines, odometry.has_value());

  // Successive localization.
  const SwitchDecision d = s.switcher.Decide(criterion, s.place, odometry.has_value());
  s.SwitchOn(d, travelled, out);
  out.switch_rule = SwitchRuleName(view_ahead ? SwitchRule::kViewAhead : d.rule);
  s.Report(m, out);

  // Lost: the similarity to I_N and I_NN collapsed for lost_seconds.
  if (s.progress.LostAfter(s.progress.Collapsed(m, s.place), t, s.o.settings.lost_seconds)) {
    s.state = NavState::kLost;
    return s.Stop(out, NavState::kLost, "similarity to I_N and I_NN collapsed");
  }
  // End of route: I_N is the last key image (no I_NN). On the frame that switched onto the last
  // edge, the measurement against the new I_N is the one made against I_NN; a view-ahead move
  // measured again against the new pair.
  if (s.prev() + 2 >= s.n_keys() &&
      s.progress.AtEnd(m, s.place, out.switched, out.switched && !view_ahead, s.last_odometry.has_value(),
                       odometry.has_value(), travelled)) {
    return s.Stop(out, NavState::kEnd, "end of route");
  }

  const ServoCommand cmd = s.servo.Command(m.law, m.mi_n, s.place, odometry.has_value(), dt);
  out.omega_lead = cmd.omega_lead;
  out.omega_law = cmd.omega_law;
  out.omega_feedforward = cmd.omega_feedforward;
  out.v = cmd.v;
  out.omega = cmd.omega;
  out.state = NavState::kLocalized;
  out.ms = MsSince(t0);
  return out;
}

}  // namespace vmap
