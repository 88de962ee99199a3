#include "lidarcast/sim/lidar_simulator.h"

#if LIDARCAST_EMBREE_MAJOR >= 4
#include <embree4/rtcore.h>
#else
#include <embree3/rtcore.h>
#endif

#include <algorithm>
#include <cmath>
#include <thread>

#include "absl/strings/str_cat.h"
#include "lidarcast/base/random.h"

namespace lidarcast::sim {
namespace {

constexpr unsigned kStaticInstance = 0;

// A committed Embree scene holding one mesh, with the mesh's materials.
struct MeshScene {
  RTCScene scene = nullptr;
  std::vector<Material> materials;
};

MeshScene BuildMeshScene(RTCDevice device, const TriangleMesh& mesh) {
  MeshScene out;
  out.scene = rtcNewScene(device);
  rtcSetSceneBuildQuality(out.scene, RTC_BUILD_QUALITY_HIGH);
  RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(
      geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), mesh.vertices.size()));
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    v[3 * i] = mesh.vertices[i].x();
    v[3 * i + 1] = mesh.vertices[i].y();
    v[3 * i + 2] = mesh.vertices[i].z();
  }
  auto* t = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0,
                                                           RTC_FORMAT_UINT3, 3 * sizeof(unsigned),
                                                           mesh.triangles.size()));
  for (size_t i = 0; i < mesh.triangles.size(); ++i) {
    for (int k = 0; k < 3; ++k) t[3 * i + k] = static_cast<unsigned>(mesh.triangles[i][k]);
  }
  rtcCommitGeometry(geom);
  rtcAttachGeometry(out.scene, geom);
  rtcReleaseGeometry(geom);
  rtcCommitScene(out.scene);
  out.materials = mesh.materials;
  return out;
}

void AttachInstance(RTCDevice device, RTCScene top, RTCScene object, const Eigen::Isometry3f& pose,
                    unsigned id) {
  RTCGeometry inst = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_INSTANCE);
  rtcSetGeometryInstancedScene(inst, object);
  const Eigen::Matrix<float, 3, 4> m = pose.matrix().topRows<3>();
  float column_major[12];
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 3; ++r) column_major[c * 3 + r] = m(r, c);
  }
  rtcSetGeometryTransform(inst, 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, column_major);
  rtcCommitGeometry(inst);
  rtcAttachGeometryByID(top, inst, id);
  rtcReleaseGeometry(inst);
}

Eigen::Isometry3d Interpolate(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double t) {
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.translation() = (1.0 - t) * a.translation() + t * b.translation();
  out.linear() =
      Eigen::Quaterniond(a.linear()).slerp(t, Eigen::Quaterniond(b.linear())).toRotationMatrix();
  return out;
}

// Whether a ray from the origin along dir (sensor frame) enters the box before max_t.
bool RayEntersBox(const Eigen::Vector3f& dir, const float lo[3], const float hi[3], float max_t) {
  float t0 = 0.0f, t1 = max_t;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(dir[k]) < 1e-9f) {
      if (0.0f < lo[k] || 0.0f > hi[k]) return false;
      continue;
    }
    float a = lo[k] / dir[k], b = hi[k] / dir[k];
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
    if (t0 > t1) return false;
  }
  return true;
}

struct RayResult {
  bool hit = false;
  Eigen::Vector3f point;
  float intensity = 0.0f;
};

}  // namespace

struct LidarSimulator::Embree {
  RTCDevice device = nullptr;
  MeshScene world;
  std::vector<MeshScene> agents;  // indexed by AgentKind
  ~Embree() {
    for (MeshScene& s : agents) rtcReleaseScene(s.scene);
    if (world.scene != nullptr) rtcReleaseScene(world.scene);
    if (device != nullptr) rtcReleaseDevice(device);
  }
};

LidarSimulator::LidarSimulator(const LidarModel& model, int threads)
    : model_(model),
      threads_(threads > 0 ? threads : std::max(1u, std::thread::hardware_concurrency())),
      embree_(std::make_unique<Embree>()) {}

absl::StatusOr<std::unique_ptr<LidarSimulator>> LidarSimulator::Create(const TriangleMesh& world,
                                                                       const LidarModel& model,
                                                                       int threads) {
  if (model.beam_elevation_deg.empty() || model.azimuth_steps < 1) {
    return absl::InvalidArgumentError("LiDAR model needs at least one beam and one azimuth step");
  }
  if (!(model.max_range_m > model.min_range_m)) {
    return absl::InvalidArgumentError("LiDAR model: max_range_m must exceed min_range_m");
  }
  if (world.triangles.empty()) return absl::InvalidArgumentError("the world mesh is empty");
  std::unique_ptr<LidarSimulator> sim(new LidarSimulator(model, threads));
  // Embree's own threads only build BVHs; rays are cast from our threads.
  sim->embree_->device = rtcNewDevice("threads=1");
  if (sim->embree_->device == nullptr) {
    return absl::InternalError(
        absl::StrCat("Embree: rtcNewDevice failed (error ", rtcGetDeviceError(nullptr), ")"));
  }
  sim->embree_->world = BuildMeshScene(sim->embree_->device, world);
  for (AgentKind kind :
       {AgentKind::kCar, AgentKind::kVan, AgentKind::kCyclist, AgentKind::kPedestrian}) {
    sim->embree_->agents.push_back(BuildMeshScene(sim->embree_->device, AgentMesh(kind)));
  }
  return sim;
}

LidarSimulator::~LidarSimulator() = default;

PointCloud LidarSimulator::Scan(const SweepPoses& poses, const std::vector<AgentState>& agents,
                                uint64_t seed) const {
  RTCDevice device = embree_->device;
  RTCScene top = rtcNewScene(device);
  rtcSetSceneFlags(top, RTC_SCENE_FLAG_DYNAMIC);
  rtcSetSceneBuildQuality(top, RTC_BUILD_QUALITY_LOW);
  AttachInstance(device, top, embree_->world.scene, Eigen::Isometry3f::Identity(), kStaticInstance);
  for (size_t i = 0; i < agents.size(); ++i) {
    AttachInstance(device, top, embree_->agents[static_cast<int>(agents[i].kind)].scene,
                   agents[i].pose, static_cast<unsigned>(i + 1));
  }
  rtcCommitScene(top);

  const int beams = static_cast<int>(model_.beam_elevation_deg.size());
  const int steps = model_.azimuth_steps;
  std::vector<RayResult> results(static_cast<size_t>(beams) * steps);
  const Eigen::Isometry3d to_sensor = poses.sensor.inverse();
  std::vector<float> cos_yaw(steps), sin_yaw(steps);
  for (int i = 0; i < steps; ++i) {
    // Left to right seen from above, starting behind the sensor, as the range image's columns.
    const double yaw = M_PI - 2.0 * M_PI * (i + 0.5) / steps;
    cos_yaw[i] = static_cast<float>(std::cos(yaw));
    sin_yaw[i] = static_cast<float>(std::sin(yaw));
  }

  auto cast_beams = [&](int first_beam, int last_beam) {
#if LIDARCAST_EMBREE_MAJOR < 4
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
#endif
    // Column-major rolling shutter: one pose per firing.
    for (int i = 0; i < steps; ++i) {
      const Eigen::Isometry3d fire =
          model_.rolling_shutter
              ? Interpolate(poses.sweep_start, poses.sweep_end, (i + 0.5) / steps)
              : poses.sensor;
      const Eigen::Vector3f origin = fire.translation().cast<float>();
      const Eigen::Matrix3f rot = fire.linear().cast<float>();
      for (int b = first_beam; b < last_beam; ++b) {
        const size_t ray = static_cast<size_t>(b) * steps + i;
        Rng rng(HashSeed(seed, ray));
        const float jitter = model_.elevation_jitter_deg > 0
                                 ? static_cast<float>(model_.elevation_jitter_deg * rng.Normal())
                                 : 0.0f;
        const float elev =
            (model_.beam_elevation_deg[b] + jitter) * static_cast<float>(M_PI / 180.0);
        const Eigen::Vector3f local(std::cos(elev) * cos_yaw[i], std::cos(elev) * sin_yaw[i],
                                    std::sin(elev));
        if (model_.ego_vehicle &&
            RayEntersBox(local, model_.ego_min, model_.ego_max, model_.max_range_m)) {
          continue;
        }
        const Eigen::Vector3f dir = rot * local;
        RTCRayHit rh;
        rh.ray.org_x = origin.x();
        rh.ray.org_y = origin.y();
        rh.ray.org_z = origin.z();
        rh.ray.dir_x = dir.x();
        rh.ray.dir_y = dir.y();
        rh.ray.dir_z = dir.z();
        rh.ray.tnear = model_.min_range_m;
        rh.ray.tfar = model_.max_range_m;
        rh.ray.mask = 0xffffffffu;
        rh.ray.flags = 0;
        rh.ray.time = 0.0f;
        rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
#if LIDARCAST_EMBREE_MAJOR >= 4
        rtcIntersect1(top, &rh);
#else
        rtcIntersect1(top, &context, &rh);
#endif
        if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) continue;
        const unsigned inst = rh.hit.instID[0];
        const MeshScene& object = inst == kStaticInstance
                                      ? embree_->world
                                      : embree_->agents[static_cast<int>(agents[inst - 1].kind)];
        Eigen::Vector3f normal(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
        if (inst != kStaticInstance) normal = agents[inst - 1].pose.linear() * normal;
        const float cos_incidence = std::abs(normal.normalized().dot(dir));
        const float reflectivity = Reflectivity(object.materials[rh.hit.primID]);
        const float range = rh.ray.tfar;
        const float signal = reflectivity * cos_incidence * (50.0f / range) * (50.0f / range);
        const float far = range / model_.max_range_m;
        if (signal < model_.min_signal ||
            rng.Bernoulli(std::min(1.0f, model_.dropout + model_.far_dropout * far * far))) {
          continue;
        }
        const float noisy = range + static_cast<float>(model_.range_noise_m * rng.Normal());
        const Eigen::Vector3d world = origin.cast<double>() + dir.cast<double>() * noisy;
        RayResult& r = results[ray];
        r.hit = true;
        r.point = (to_sensor * world).cast<float>();
        // KITTI's intensities sit mostly at 0.2-0.4 and depend on the angle of incidence far
        // less than a Lambertian echo would: an offset, the reflectivity, a weak cosine term.
        r.intensity = std::clamp(model_.intensity_offset +
                                     model_.intensity_gain * reflectivity *
                                         (1.0f - model_.intensity_cos_weight +
                                          model_.intensity_cos_weight * cos_incidence) +
                                     static_cast<float>(model_.intensity_noise * rng.Normal()),
                                 0.0f, 1.0f);
      }
    }
  };
  std::vector<std::thread> workers;
  const int per = (beams + threads_ - 1) / threads_;
  for (int t = 1; t < threads_; ++t) {
    const int first = std::min(beams, t * per);
    workers.emplace_back(cast_beams, first, std::min(beams, first + per));
  }
  cast_beams(0, std::min(beams, per));
  for (std::thread& w : workers) w.join();
  rtcReleaseScene(top);

  PointCloud cloud;
  cloud.points.reserve(results.size());
  cloud.intensity.reserve(results.size());
  for (const RayResult& r : results) {
    if (!r.hit) continue;
    cloud.points.push_back(r.point);
    cloud.intensity.push_back(r.intensity);
  }
  return cloud;
}

}  // namespace lidarcast::sim
