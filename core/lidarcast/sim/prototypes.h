// Low-polygon models of road users, in their own frame: x forward, y left, z up, origin on the
// ground below the centre of the body.
#pragma once

#include <Eigen/Core>

#include "lidarcast/sim/mesh.h"

namespace lidarcast::sim {

enum class AgentKind { kCar, kVan, kCyclist, kPedestrian };

const char* AgentKindName(AgentKind kind);
// Length, width and height of the agent's bounding box.
Eigen::Vector3f AgentSize(AgentKind kind);
TriangleMesh AgentMesh(AgentKind kind);

}  // namespace lidarcast::sim
