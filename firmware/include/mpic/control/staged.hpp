// A configuration double buffer: the value in force and one accepted value not yet in force,
// applied between two steps (so that a step never sees half a configuration). Used by the
// controller for its compiled parameters and by the control loop for its own settings.
#pragma once

namespace mpic::control {

template <typename T>
class Staged {
 public:
  /// Accept v; it comes into force at the next apply().
  void stage(const T& v) {
    pending_ = v;
    pending_valid_ = true;
  }
  /// Bring the staged value into force; true if there was one.
  bool apply() {
    if (!pending_valid_) return false;
    active_ = pending_;
    active_valid_ = true;
    pending_valid_ = false;
    return true;
  }
  /// A value is in force.
  bool active() const { return active_valid_; }
  /// A value is staged, not yet in force.
  bool pending() const { return pending_valid_; }
  /// The value in force (value-initialised before the first apply()).
  const T& value() const { return active_; }

 private:
  T active_{};
  T pending_{};
  bool active_valid_ = false;
  bool pending_valid_ = false;
};

}  // namespace mpic::control
