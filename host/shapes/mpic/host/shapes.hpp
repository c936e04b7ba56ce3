// The controller shapes a host program built, and the one mapping from a run-time shape
// (scalar, joints N, virtual end-points NV) to the program's compile-time instantiation.
//
// The controller and the control loop are templates over (Scalar, N, NV); a host program
// (the C ABI in host/ctl_abi/, the firmware node in host_sim/firmware_node/) picks one from
// its run-time arguments. Each program names the shapes it built per scalar as a ShapeList
// (a ShapesFor<ScalarKind> template) and calls dispatch(); the instantiations themselves are
// explicit instantiations in the program's own translation units (one per scalar or per
// joint count, so that they compile in parallel), and a shape listed but not instantiated is
// a link error. A shape not listed yields R{} (a null factory result).
#pragma once

#include <type_traits>

#include "mpic/fixed/fixed.hpp"

namespace mpic::host {

/// The scalars of the host builds; the values are mpic_ctl.h's MPIC_CTL_FIXED/FLOAT/DOUBLE.
enum class ScalarKind : int { kFixed = 0, kFloat = 1, kDouble = 2 };

/// The C++ type of each scalar: the firmware's Q format, float, double.
template <ScalarKind K>
struct ScalarOf;
template <>
struct ScalarOf<ScalarKind::kFixed> {
  using type = fx::Fixed<25>;
};
template <>
struct ScalarOf<ScalarKind::kFloat> {
  using type = float;
};
template <>
struct ScalarOf<ScalarKind::kDouble> {
  using type = double;
};

/// "fixed", "float", "double" ("?" for a value outside the enum).
constexpr const char* scalar_name(ScalarKind k) {
  switch (k) {
    case ScalarKind::kFixed: return "fixed";
    case ScalarKind::kFloat: return "float";
    case ScalarKind::kDouble: return "double";
  }
  return "?";
}

/// A type as a value (the scalar handed to a dispatch's callback).
template <typename T>
struct TypeTag {
  using type = T;
};

/// One compile-time shape: N joints, NV virtual end-points.
template <int N, int NV>
struct Shape {
  static constexpr int kJoints = N;
  static constexpr int kVirtual = NV;
};

template <typename... Shapes>
struct ShapeList {};

/// The shapes with N joints: NV = 0, 1, 2.
template <int N>
using ShapesWithJoints = ShapeList<Shape<N, 0>, Shape<N, 1>, Shape<N, 2>>;

/// Every shape the controller supports: N = 2..6 x NV = 0..2.
using AllShapes = ShapeList<Shape<2, 0>, Shape<2, 1>, Shape<2, 2>,  //
                            Shape<3, 0>, Shape<3, 1>, Shape<3, 2>,  //
                            Shape<4, 0>, Shape<4, 1>, Shape<4, 2>,  //
                            Shape<5, 0>, Shape<5, 1>, Shape<5, 2>,  //
                            Shape<6, 0>, Shape<6, 1>, Shape<6, 2>>;

namespace detail {
template <typename R, typename Make, typename... S>
R dispatch_shape(ShapeList<S...>, int n, int nv, Make& make) {
  R out{};
  // The first (and only) entry equal to (n, nv) makes the result.
  static_cast<void>(((n == S::kJoints && nv == S::kVirtual ? (out = make(S{}), true) : false) || ...));
  return out;
}
}  // namespace detail

/// make(Shape<N, NV>{}) for the entry of List with (N, NV) == (n, nv); R{} if there is none.
template <typename List, typename R, typename Make>
R dispatch_shape(int n, int nv, Make&& make) {
  return detail::dispatch_shape<R>(List{}, n, nv, make);
}

/// Whether (n, nv) is in List.
template <typename List>
bool has_shape(int n, int nv) {
  return dispatch_shape<List, bool>(n, nv, [](auto) { return true; });
}

/// make(TypeTag<ScalarOf<kind>::type>{}, Shape<N, NV>{}) for the shape (n, nv) among
/// ShapesFor<kind>::type; R{} if kind is not a ScalarKind or (n, nv) is not among them.
template <template <ScalarKind> class ShapesFor, typename R, typename Make>
R dispatch(ScalarKind kind, int n, int nv, Make&& make) {
  const auto with = [&](auto scalar_tag) {
    using Tag = decltype(scalar_tag);
    return dispatch_shape<typename ShapesFor<Tag::value>::type, R>(
        n, nv, [&](auto shape) { return make(TypeTag<typename ScalarOf<Tag::value>::type>{}, shape); });
  };
  switch (kind) {
    case ScalarKind::kFixed: return with(std::integral_constant<ScalarKind, ScalarKind::kFixed>{});
    case ScalarKind::kFloat: return with(std::integral_constant<ScalarKind, ScalarKind::kFloat>{});
    case ScalarKind::kDouble: return with(std::integral_constant<ScalarKind, ScalarKind::kDouble>{});
  }
  return R{};
}

}  // namespace mpic::host
