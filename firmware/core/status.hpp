// The small closed set of errors the portable core reports (libcanard style: no exceptions, no
// strings built at run time). A Status names what went wrong, which field and which element, so the
// host can turn it into a full message ("patch spring 17: ks = -3, expected a finite value >= 0").
#pragma once

namespace hapticsim::core {

enum class StatusCode : unsigned char {
  kOk = 0,
  kCapacity,      // a fixed capacity (template parameter) would be exceeded
  kBadIndex,      // an index is out of range or repeats a node where distinct nodes are needed
  kBadValue,      // a value is not finite or outside its documented range
  kDegenerate,    // geometry without a defined answer (zero-area face, zero axis)
  kBusy,          // the request must wait (a published patch not yet taken by the tick)
  kUnsupported,   // the build leaves this feature out (core/features.hpp)
};

enum class Field : unsigned char {
  kNone = 0,
  kNodePosition,
  kNodeHome,
  kNodeMass,
  kHomeSpring,
  kSpringNodes,
  kSpringParams,
  kReturnSpringParams,
  kFaceNodes,
  kFaceFriction,
  kToolAxis,
  kToolPoint,
  kTechniqueParams,
  kForceLaw,
  kNodeId,
  kFaceId,
  kPatch,
};

struct Status {
  StatusCode code = StatusCode::kOk;
  Field field = Field::kNone;
  int index = -1;  // element index within `field` (node, spring or face), -1 when not applicable
  constexpr bool ok() const { return code == StatusCode::kOk; }
};

constexpr const char* to_string(StatusCode c) {
  switch (c) {
    case StatusCode::kOk: return "ok";
    case StatusCode::kCapacity: return "capacity exceeded";
    case StatusCode::kBadIndex: return "index out of range";
    case StatusCode::kBadValue: return "value not finite or out of range";
    case StatusCode::kDegenerate: return "degenerate geometry";
    case StatusCode::kBusy: return "busy";
    case StatusCode::kUnsupported: return "not in this build";
  }
  return "unknown";
}

constexpr const char* to_string(Field f) {
  switch (f) {
    case Field::kNone: return "-";
    case Field::kNodePosition: return "node.position";
    case Field::kNodeHome: return "node.home";
    case Field::kNodeMass: return "node.mass (expected finite > 0)";
    case Field::kHomeSpring: return "node.home_spring (expected finite ks >= 0, kd >= 0, rest >= 0)";
    case Field::kSpringNodes: return "spring.nodes (expected two distinct existing nodes)";
    case Field::kSpringParams: return "spring.params (expected finite ks >= 0, kd >= 0, rest >= 0)";
    case Field::kReturnSpringParams: return "spring.return_params (expected finite ks >= 0, kd >= 0, rest >= 0)";
    case Field::kFaceNodes: return "face.nodes (expected three distinct existing nodes)";
    case Field::kFaceFriction: return "face.friction (expected finite >= 0)";
    case Field::kToolAxis: return "tool.axis (expected finite, non-zero)";
    case Field::kToolPoint: return "tool.point (expected finite)";
    case Field::kTechniqueParams: return "technique params";
    case Field::kForceLaw: return "patch.law (expected Hooke, or the power law with a finite exponent >= 1)";
    case Field::kNodeId: return "node.id (expected unique host ids)";
    case Field::kFaceId: return "face.id (expected unique host ids)";
    case Field::kPatch: return "patch (expected >= 3 nodes, >= 1 face, >= 1 free node, finalized)";
  }
  return "unknown";
}

}  // namespace hapticsim::core
