// The pile environment on ODE. Pipeline of a step: check the action -> Bernoulli(p_g)
// -> delete if stuck, else lift it out -> settle -> drop the items that left the
// crate -> reward -> termination. Reset drops the items one at a time, each settled.
#include "sim/pile_sim.hpp"
#include "common/hashing.hpp"

#include "sim/ode_contact.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <mutex>
#include <limits>
#include <numeric>

namespace deepbin {
namespace {

using ode_contact::GeomInfo;

constexpr double kCrateFriction = 0.5;
constexpr double kFloorCollisionThickness_m = 0.05;
// Behind each 2 mm wall, a thick backing slab from the floor slab's bottom to this far below
// the rim: what a push drives into a wall meets the backing instead of passing through the
// thin plate (a plate's penetration depth is at most half its thickness, so the push's jam
// stop never saw it: bench physics found a wrench 10 mm through a wall). Below the rim only,
// so the rim stays the wall's own 2 mm and what goes over it falls out as before.
constexpr double kWallBackingThickness_m = 0.03;
constexpr double kWallBackingBelowRim_m = 0.02;
constexpr int kContactBuffer = 32;
constexpr double kDropStartGap_m = 0.01;  // a dropped item starts this far above what is under it
constexpr double kLiftClearance_m = 0.01;       // the lift ends early once the item hangs this far above the rest
constexpr double kLiftClearInterval_s = 0.02;   //   and has touched nothing for this long
constexpr int kPusherSlot = -2;                 // GeomInfo::pile_slot of the pusher's geoms
constexpr double kMaxPushLength_m = 0.5;

double uniform(std::mt19937_64& rng, double lo, double hi) {
  // Our own mapping (53 random bits), identical on every standard library.
  const double u = static_cast<double>(rng() >> 11) * (1.0 / 9007199254740992.0);
  return lo + (hi - lo) * u;
}

Eigen::Quaterniond uniformRotation(std::mt19937_64& rng) {
  // Shoemake's method: uniform over SO(3).
  const double u1 = uniform(rng, 0, 1), u2 = uniform(rng, 0, 2 * M_PI), u3 = uniform(rng, 0, 2 * M_PI);
  const double a = std::sqrt(1 - u1), b = std::sqrt(u1);
  return Eigen::Quaterniond(a * std::sin(u2), a * std::cos(u2), b * std::sin(u3), b * std::cos(u3)).normalized();
}

/// The seed's drop orientation (SimConfig::drop_euler_angles).
Eigen::Quaterniond eulerRotation(std::mt19937_64& rng) {
  const double roll = uniform(rng, 0, 2 * M_PI), pitch = uniform(rng, 0, 2 * M_PI), yaw = uniform(rng, 0, 2 * M_PI);
  return eulerXyzQuaternion(roll, pitch, yaw);
}

/// An item part made ready for ODE once: shape parameters, the hull in the part's own
/// frame, and the arrays dCreateConvex keeps pointers to.
struct CompiledPart {
  ItemPart::Shape shape;
  Eigen::Isometry3d pose_in_item;
  Eigen::Vector3d box_size_m;
  double radius_m, length_m;
  ConvexPolyhedron hull_local;
  std::unique_ptr<ConvexContactShape> contact_shape;  // hull_local prepared for the collider
  std::vector<dReal> planes, points;
  std::vector<unsigned> polygons;
};

struct CompiledItem {
  std::vector<CompiledPart> parts;
  double bounding_radius_m = 0.0;           // of all part vertices about the centre of mass
  std::vector<Eigen::Vector3d> hull_points;  // every part's hull vertices, item frame
};

/// Extents of the item's points rotated by `q`: min and max corner, item centred at 0.
Eigen::AlignedBox3d rotatedBounds(const CompiledItem& item, const Eigen::Quaterniond& q) {
  Eigen::AlignedBox3d box;
  const Eigen::Matrix3d r = q.toRotationMatrix();
  for (const auto& p : item.hull_points) box.extend(r * p);
  return box;
}

CompiledItem compileItem(const ItemModel& item) {
  CompiledItem compiled;
  for (const ItemPart& part : item.parts) {
    CompiledPart c;
    c.shape = part.shape;
    c.pose_in_item = part.pose_in_item;
    c.box_size_m = part.box_size_m;
    c.radius_m = part.radius_m;
    c.length_m = part.length_m;
    if (part.shape == ItemPart::Shape::Box) {
      c.hull_local = ode_contact::boxPolyhedron(part.box_size_m);
    } else {
      c.hull_local = part.hull;
      c.hull_local.transform(part.pose_in_item.inverse());
    }
    if (part.shape == ItemPart::Shape::Convex && !c.hull_local.vertices.empty()) {
      // ODE's convex geom wants its frame's origin inside the hull: use the centroid.
      Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
      for (const auto& v : c.hull_local.vertices) centroid += v;
      centroid /= static_cast<double>(c.hull_local.vertices.size());
      c.hull_local.transform(Eigen::Isometry3d(Eigen::Translation3d(-centroid)));
      c.pose_in_item = c.pose_in_item * Eigen::Translation3d(centroid);
    }
    c.contact_shape = std::make_unique<ConvexContactShape>(c.hull_local, item.name.c_str());
    for (const auto& v : c.hull_local.vertices) {
      compiled.hull_points.push_back(c.pose_in_item * v);
      compiled.bounding_radius_m = std::max(compiled.bounding_radius_m, compiled.hull_points.back().norm());
    }
    if (part.shape == ItemPart::Shape::Convex) {
      for (const auto& f : c.hull_local.faces) {
        c.planes.insert(c.planes.end(), {f.normal.x(), f.normal.y(), f.normal.z(), f.offset});
        c.polygons.push_back(static_cast<unsigned>(f.vertex_indices.size()));
        for (int i : f.vertex_indices) c.polygons.push_back(static_cast<unsigned>(i));
      }
      for (const auto& v : c.hull_local.vertices) c.points.insert(c.points.end(), {v.x(), v.y(), v.z()});
    }
    compiled.parts.push_back(std::move(c));
  }
  return compiled;
}

double angleBetween(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return 2.0 * std::acos(std::min(1.0, std::abs(a.dot(b))));
}

/// The largest change of one quaternion component (x, y, z, w), as the seed's settle test.
double largestComponentChange(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return (a.coeffs() - b.coeffs()).cwiseAbs().maxCoeff();
}

void odeInitOnce() {
  static std::once_flag once;
  std::call_once(once, [] {
    dInitODE2(0);
    ode_contact::installPolyhedralColliders();
  });
  dAllocateODEDataForThread(dAllocateMaskAll);
}

}  // namespace

Eigen::Quaterniond eulerXyzQuaternion(double roll_rad, double pitch_rad, double yaw_rad) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()) *
                            Eigen::AngleAxisd(pitch_rad, Eigen::Vector3d::UnitY()) *
                            Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitX()));
}

/// The ODE side of the simulator: world, spaces, the crate, and one body per item in
/// the pile. Pile order is drop order; GeomInfo::pile_slot follows it.
struct PileSim::World {
  struct PileBody {
    int item_id;
    dBodyID body;
    dSpaceID space;
    double friction;
    std::vector<std::unique_ptr<GeomInfo>> infos;
  };

  const SimConfig& config;
  dWorldID world = nullptr;
  dSpaceID top = nullptr;
  dSpaceID crate_space = nullptr;
  dJointGroupID contact_group = nullptr;
  std::vector<CompiledItem> compiled;              // per catalog item
  std::vector<ConvexContactShape> crate_shapes;     // floor, 4 walls, 4 backings
  std::vector<std::unique_ptr<GeomInfo>> crate_infos;
  std::vector<PileBody> pile;
  dBodyID lifted = nullptr;                         // kinematic body being removed
  dBodyID pusher = nullptr;                         // the closed gripper during a push
  dSpaceID pusher_space = nullptr;
  std::vector<ConvexContactShape> pusher_shapes;
  std::vector<std::unique_ptr<GeomInfo>> pusher_infos;
  int lifted_contacts = 0;                          // contacts of the lifted body in the last step
  double step_max_depth_m = 0.0;                    // deepest item contact this step
  bool exploded = false;

  explicit World(const SimConfig& cfg) : config(cfg) {
    world = dWorldCreate();
    // Auto-disable defaults are copied into each body at dBodyCreate: set them first.
    dWorldSetGravity(world, 0, 0, -cfg.gravity_m_s2);
    dWorldSetERP(world, cfg.erp);
    dWorldSetCFM(world, cfg.cfm);
    dWorldSetQuickStepNumIterations(world, cfg.solver_iterations);
    dWorldSetContactMaxCorrectingVel(world, cfg.max_correcting_velocity_m_s);
    dWorldSetContactSurfaceLayer(world, cfg.surface_layer_m);
    dWorldSetLinearDamping(world, cfg.linear_damping);
    dWorldSetAngularDamping(world, cfg.angular_damping);
    dWorldSetAutoDisableFlag(world, 1);
    dWorldSetAutoDisableLinearThreshold(world, 0.01);
    dWorldSetAutoDisableAngularThreshold(world, 0.05);
    dWorldSetAutoDisableSteps(world, 10);
    dWorldSetAutoDisableAverageSamplesCount(world, 4);
    top = dSimpleSpaceCreate(nullptr);
    crate_space = dSimpleSpaceCreate(top);
    dGeomSetData(reinterpret_cast<dGeomID>(crate_space), nullptr);
    contact_group = dJointGroupCreate(0);
    buildCrate();
  }

  ~World() {
    removePusher();
    clearPile();
    dJointGroupDestroy(contact_group);
    dSpaceDestroy(top);  // destroys the crate space and its geoms (cleanup on by default)
    dWorldDestroy(world);
  }

  void buildCrate() {
    const double s = config.crate.inner_size_m, w = config.crate.wall_m;
    // The floor collides as a thick slab below its real top surface, so that an item
    // hitting it at drop speed (several mm per step) cannot tunnel through a 2 mm plate.
    const double floor_m = std::max(w, kFloorCollisionThickness_m);
    struct Slab { Eigen::Vector3d size, centre; };
    const Slab slabs[5] = {
        {{s + 2 * w, s + 2 * w, floor_m}, {0, 0, -floor_m / 2}},
        {{w, s + 2 * w, s}, {s / 2 + w / 2, 0, s / 2}},
        {{w, s + 2 * w, s}, {-s / 2 - w / 2, 0, s / 2}},
        {{s, w, s}, {0, s / 2 + w / 2, s / 2}},
        {{s, w, s}, {0, -s / 2 - w / 2, s / 2}},
    };
    const double b = kWallBackingThickness_m, backing_top = s - kWallBackingBelowRim_m;
    const double backing_h = backing_top + floor_m, backing_z = 0.5 * (backing_top - floor_m);
    const Slab backings[4] = {
        {{b, s + 2 * w + 2 * b, backing_h}, {s / 2 + w + b / 2, 0, backing_z}},
        {{b, s + 2 * w + 2 * b, backing_h}, {-s / 2 - w - b / 2, 0, backing_z}},
        {{s + 2 * w, b, backing_h}, {0, s / 2 + w + b / 2, backing_z}},
        {{s + 2 * w, b, backing_h}, {0, -s / 2 - w - b / 2, backing_z}},
    };
    crate_shapes.reserve(9);  // GeomInfo points into it
    auto add_slab = [&](const Slab& slab, const char* name) {
      dGeomID g = dCreateBox(crate_space, slab.size.x(), slab.size.y(), slab.size.z());
      dGeomSetPosition(g, slab.centre.x(), slab.centre.y(), slab.centre.z());
      crate_shapes.emplace_back(ode_contact::boxPolyhedron(slab.size), name);
      crate_infos.push_back(std::make_unique<GeomInfo>(GeomInfo{-1, &crate_shapes.back()}));
      dGeomSetData(g, crate_infos.back().get());
    };
    for (const Slab& slab : slabs) add_slab(slab, "crate wall");
    if (backing_top > 0.0) {
      for (const Slab& slab : backings) add_slab(slab, "crate wall backing");
    }
  }

  void clearPile() {
    for (PileBody& b : pile) {
      dSpaceDestroy(b.space);  // and its geoms
      dBodyDestroy(b.body);
    }
    pile.clear();
    lifted = nullptr;
  }

  void renumber() {
    for (std::size_t slot = 0; slot < pile.size(); ++slot) {
      for (auto& info : pile[slot].infos) info->pile_slot = static_cast<int>(slot);
    }
  }

  void removeSlot(std::size_t slot) {
    if (pile[slot].body == lifted) lifted = nullptr;
    dSpaceDestroy(pile[slot].space);
    dBodyDestroy(pile[slot].body);
    pile.erase(pile.begin() + static_cast<std::ptrdiff_t>(slot));
    renumber();
  }

  /// The closed gripper (fingers, palm, wrist stub as its bounding box) as a kinematic body
  /// with its fingertip centre at `tip` and the gripper frame at `orientation`.
  void addPusher(const ParallelJawGripper& gripper, const Eigen::Vector3d& tip, const Eigen::Quaterniond& orientation) {
    removePusher();
    std::vector<GripperBox> boxes;
    for (const GripperBox& b : gripper.collisionBoxes(0.0)) boxes.push_back(b);
    if (gripper.hasWrist()) {
      boxes.push_back(GripperBox{gripper.wristCenter(),
                                 Eigen::Vector3d(gripper.wrist_diameter_m, gripper.wrist_diameter_m, gripper.wrist_length_m)});
    }
    pusher = dBodyCreate(world);
    pusher_space = dSimpleSpaceCreate(top);
    dGeomSetData(reinterpret_cast<dGeomID>(pusher_space), pusher);
    pusher_shapes.clear();
    pusher_shapes.reserve(boxes.size());
    pusher_infos.clear();
    for (const GripperBox& b : boxes) {
      dGeomID g = dCreateBox(pusher_space, b.size_m.x(), b.size_m.y(), b.size_m.z());
      pusher_shapes.emplace_back(ode_contact::boxPolyhedron(b.size_m), "gripper");
      pusher_infos.push_back(std::make_unique<GeomInfo>(GeomInfo{kPusherSlot, &pusher_shapes.back()}));
      dGeomSetData(g, pusher_infos.back().get());
      dGeomSetBody(g, pusher);
      dGeomSetOffsetPosition(g, b.center_m.x(), b.center_m.y(), b.center_m.z());
    }
    dBodySetKinematic(pusher);
    dBodySetAutoDisableFlag(pusher, 0);
    dBodySetPosition(pusher, tip.x(), tip.y(), tip.z());
    const Eigen::Quaterniond q = orientation.normalized();
    const dQuaternion dq = {q.w(), q.x(), q.y(), q.z()};
    dBodySetQuaternion(pusher, dq);
  }

  void removePusher() {
    if (pusher == nullptr) return;
    dSpaceDestroy(pusher_space);
    dBodyDestroy(pusher);
    pusher = nullptr;
    pusher_space = nullptr;
  }

  void addItem(int item_id, const ItemModel& model, const Eigen::Vector3d& position,
               const Eigen::Quaterniond& orientation, double friction) {
    PileBody b{item_id, dBodyCreate(world), dSimpleSpaceCreate(top), friction, {}};
    dGeomSetData(reinterpret_cast<dGeomID>(b.space), b.body);
    dMass mass;
    dMassSetZero(&mass);
    mass.mass = model.mass.mass_kg;
    const Eigen::Matrix3d& I = model.mass.inertia_about_com;
    dMassSetParameters(&mass, model.mass.mass_kg, 0, 0, 0, I(0, 0), I(1, 1), I(2, 2), I(0, 1), I(0, 2), I(1, 2));
    dBodySetMass(b.body, &mass);
    for (const CompiledPart& part : compiled[item_id].parts) {
      dGeomID g = nullptr;
      switch (part.shape) {
        case ItemPart::Shape::Box:
          g = dCreateBox(b.space, part.box_size_m.x(), part.box_size_m.y(), part.box_size_m.z());
          break;
        case ItemPart::Shape::Sphere: g = dCreateSphere(b.space, part.radius_m); break;
        case ItemPart::Shape::Cylinder: g = dCreateCylinder(b.space, part.radius_m, part.length_m); break;
        case ItemPart::Shape::Capsule: g = dCreateCapsule(b.space, part.radius_m, part.length_m); break;
        case ItemPart::Shape::Convex:
          g = dCreateConvex(b.space, part.planes.data(), static_cast<unsigned>(part.planes.size() / 4),
                            part.points.data(), static_cast<unsigned>(part.points.size() / 3),
                            part.polygons.data());
          break;
      }
      b.infos.push_back(std::make_unique<GeomInfo>(GeomInfo{static_cast<int>(pile.size()), part.contact_shape.get()}));
      dGeomSetData(g, b.infos.back().get());
      dGeomSetBody(g, b.body);
      const Eigen::Vector3d& t = part.pose_in_item.translation();
      dGeomSetOffsetPosition(g, t.x(), t.y(), t.z());
      dMatrix3 r;
      ode_contact::toOdeRotation(part.pose_in_item.linear(), r);
      dGeomSetOffsetRotation(g, r);
    }
    dBodySetPosition(b.body, position.x(), position.y(), position.z());
    const Eigen::Quaterniond q = orientation.normalized();
    const dQuaternion dq = {q.w(), q.x(), q.y(), q.z()};
    dBodySetQuaternion(b.body, dq);
    pile.push_back(std::move(b));
  }

  static void nearCallback(void* data, dGeomID o1, dGeomID o2) {
    auto* self = static_cast<World*>(data);
    if (dGeomIsSpace(o1) || dGeomIsSpace(o2)) {
      // Item spaces carry their body as data; skip pairs that cannot produce a contact.
      auto spaceBody = [](dGeomID g) { return dGeomIsSpace(g) ? static_cast<dBodyID>(dGeomGetData(g)) : dGeomGetBody(g); };
      dBodyID b1 = spaceBody(o1), b2 = spaceBody(o2);
      const bool active1 = b1 != nullptr && dBodyIsEnabled(b1), active2 = b2 != nullptr && dBodyIsEnabled(b2);
      if (!active1 && !active2) return;
      dSpaceCollide2(o1, o2, data, &World::nearCallback);
      return;
    }
    dBodyID b1 = dGeomGetBody(o1), b2 = dGeomGetBody(o2);
    if (b1 == b2) return;
    const bool dyn1 = b1 != nullptr && !dBodyIsKinematic(b1), dyn2 = b2 != nullptr && !dBodyIsKinematic(b2);
    if (!dyn1 && !dyn2) return;
    const bool enabled1 = b1 != nullptr && dBodyIsEnabled(b1), enabled2 = b2 != nullptr && dBodyIsEnabled(b2);
    if (!enabled1 && !enabled2) return;
    // Most cylinder-box pairs whose boxes overlap are still apart; a cheap exact test saves
    // ODE's costly collider for them (the pair would give no contact either way).
    if (ode_contact::certainlyApart(o1, o2)) return;
    dContact contacts[kContactBuffer];
    const int max_contacts = std::min(self->config.max_contacts_per_pair, kContactBuffer);
    const int n = dCollide(o1, o2, max_contacts, &contacts[0].geom, sizeof(dContact));
    if (n == 0) return;
    const bool involves_lifted = self->lifted != nullptr && (b1 == self->lifted || b2 == self->lifted);
    const bool involves_pusher = self->pusher != nullptr && (b1 == self->pusher || b2 == self->pusher);
    if (involves_lifted) self->lifted_contacts += n;
    if (involves_lifted || involves_pusher) {
      // A kinematic body does not wake what it touches: wake it here.
      if (b1 != nullptr && !dBodyIsKinematic(b1)) dBodyEnable(b1);
      if (b2 != nullptr && !dBodyIsKinematic(b2)) dBodyEnable(b2);
    }
    const double mu = std::sqrt(self->frictionOf(o1) * self->frictionOf(o2));
    for (int i = 0; i < n; ++i) {
      dContact& c = contacts[i];
      if (!std::isfinite(c.geom.depth) || !std::isfinite(c.geom.normal[0])) continue;
      c.surface.mode = dContactApprox1;
      c.surface.mu = mu;
      if (!involves_lifted && !involves_pusher) {
        self->step_max_depth_m = std::max(self->step_max_depth_m, static_cast<double>(c.geom.depth));
      }
      dJointID j = dJointCreateContact(self->world, self->contact_group, &c);
      dJointAttach(j, b1, b2);
    }
  }

  double frictionOf(dGeomID g) const {
    const auto* info = static_cast<const GeomInfo*>(dGeomGetData(g));
    if (info == nullptr || info->pile_slot < 0) return kCrateFriction;
    return pile[static_cast<std::size_t>(info->pile_slot)].friction;
  }

  /// One physics step; returns the deepest contact between items or item and crate.
  double physicsStep() {
    step_max_depth_m = 0.0;
    lifted_contacts = 0;
    dSpaceCollide(top, this, &World::nearCallback);
    dWorldQuickStep(world, config.step_s);
    dJointGroupEmpty(contact_group);
    return step_max_depth_m;
  }

  Eigen::Vector3d position(std::size_t slot) const {
    const dReal* p = dBodyGetPosition(pile[slot].body);
    return {p[0], p[1], p[2]};
  }
  Eigen::Quaterniond orientation(std::size_t slot) const {
    const dReal* q = dBodyGetQuaternion(pile[slot].body);
    return Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
  }
  Eigen::AlignedBox3d bounds(std::size_t slot) const { return spaceBounds(pile[slot].space); }
  static Eigen::AlignedBox3d spaceBounds(dSpaceID space) {
    dReal aabb[6];
    dGeomGetAABB(reinterpret_cast<dGeomID>(space), aabb);
    return Eigen::AlignedBox3d(Eigen::Vector3d(aabb[0], aabb[2], aabb[4]), Eigen::Vector3d(aabb[1], aabb[3], aabb[5]));
  }

  bool bodyIsSane(std::size_t slot) const {
    const dReal* v = dBodyGetLinearVel(pile[slot].body);
    const dReal* w = dBodyGetAngularVel(pile[slot].body);
    for (int k = 0; k < 3; ++k) {
      if (!std::isfinite(v[k]) || !std::isfinite(w[k])) return false;
    }
    return poseIsFinite(slot) && Eigen::Vector3d(v[0], v[1], v[2]).norm() <= config.explosion_speed_m_s &&
           Eigen::Vector3d(w[0], w[1], w[2]).norm() <= 50.0 * config.explosion_speed_m_s;
  }
  /// The body's position and quaternion are finite.
  bool poseIsFinite(std::size_t slot) const {
    const dReal* p = dBodyGetPosition(pile[slot].body);
    const dReal* q = dBodyGetQuaternion(pile[slot].body);
    return std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]) && std::isfinite(q[0]) &&
           std::isfinite(q[1]) && std::isfinite(q[2]) && std::isfinite(q[3]);
  }

  void enableAll() {
    for (PileBody& b : pile) dBodyEnable(b.body);
  }

  /// True when the item is out of the crate for good: below the floor range, outside
  /// the crate's footprint below its rim, or (while another item is lifted, which is
  /// the only way up) above the ceiling range.
  bool isGone(std::size_t slot) const {
    const Eigen::Vector3d p = position(slot);
    if (p.z() < config.gone_z_min_m || (lifted != nullptr && p.z() > config.gone_z_max_m)) return true;
    const double half_outer = config.crate.inner_size_m / 2 + config.crate.wall_m;
    return (std::abs(p.x()) > half_outer || std::abs(p.y()) > half_outer) && p.z() < config.crate.inner_size_m;
  }
  /// True when the centre of mass is not above the crate's inner floor area.
  bool isOutsideCrate(std::size_t slot) const {
    const Eigen::Vector3d p = position(slot);
    const double half_inner = config.crate.inner_size_m / 2;
    return isGone(slot) || p.z() > config.gone_z_max_m || std::abs(p.x()) > half_inner ||
           std::abs(p.y()) > half_inner;
  }

  /// Deepest contact between the item in `slot` and the crate [m].
  double crateContactDepth(std::size_t slot) const {
    double deepest = 0.0;
    dContactGeom contacts[kContactBuffer];
    const int num_crate = dSpaceGetNumGeoms(crate_space);
    const int num_parts = dSpaceGetNumGeoms(pile[slot].space);
    for (int c = 0; c < num_crate; ++c) {
      dGeomID wall = dSpaceGetGeom(crate_space, c);
      for (int p = 0; p < num_parts; ++p) {
        const int n = dCollide(dSpaceGetGeom(pile[slot].space, p), wall, kContactBuffer, contacts, sizeof(dContactGeom));
        for (int i = 0; i < n; ++i) deepest = std::max(deepest, static_cast<double>(contacts[i].depth));
      }
    }
    return deepest;
  }
};

PileSim::PileSim(const Catalog& catalog, const SimConfig& config, const ParallelJawGripper& gripper)
    : catalog_(catalog), config_(config), gripper_(gripper) {
  config_.validate();
  gripper_.validate();
  if (static_cast<int>(catalog_.items.size()) < config_.items_per_episode) {
    throw std::invalid_argument(fmt::format("catalog has {} usable items, fewer than items_per_episode = {}",
                                            catalog_.items.size(), config_.items_per_episode));
  }
  odeInitOnce();
  world_ = std::make_unique<World>(config_);
  world_->compiled.reserve(catalog_.items.size());
  for (const ItemModel& item : catalog_.items) {
    if (item.parts.empty()) throw std::invalid_argument(fmt::format("catalog item '{}' has no collision parts", item.name));
    if (!(item.mass.mass_kg > 0.0)) throw std::invalid_argument(fmt::format("catalog item '{}' has mass {} kg", item.name, item.mass.mass_kg));
    world_->compiled.push_back(compileItem(item));
  }
}

PileSim::~PileSim() = default;

double PileSim::currentMaxPenetration() const {
  double deepest = 0.0;
  World& w = *world_;
  dContactGeom contacts[kContactBuffer];
  for (std::size_t i = 0; i < w.pile.size(); ++i) {
    deepest = std::max(deepest, w.crateContactDepth(i));
    for (std::size_t j = i + 1; j < w.pile.size(); ++j) {
      const int ni = dSpaceGetNumGeoms(w.pile[i].space), nj = dSpaceGetNumGeoms(w.pile[j].space);
      for (int a = 0; a < ni; ++a) {
        for (int b = 0; b < nj; ++b) {
          const int n = dCollide(dSpaceGetGeom(w.pile[i].space, a), dSpaceGetGeom(w.pile[j].space, b),
                                 kContactBuffer, contacts, sizeof(dContactGeom));
          for (int k = 0; k < n; ++k) deepest = std::max(deepest, static_cast<double>(contacts[k].depth));
        }
      }
    }
  }
  return deepest;
}

SettleStats PileSim::settle() {
  World& w = *world_;
  SettleStats stats;
  const int steps_per_check = std::max(1, static_cast<int>(std::lround(config_.settle_interval_s / config_.step_s)));
  const int max_steps = static_cast<int>(std::ceil(config_.settle_cap_s / config_.step_s));
  const int min_steps = static_cast<int>(std::ceil(config_.settle_min_s / config_.step_s));
  std::vector<Eigen::Vector3d> last_position;
  std::vector<Eigen::Quaterniond> last_orientation;
  auto snapshot = [&] {
    last_position.clear();
    last_orientation.clear();
    for (std::size_t i = 0; i < w.pile.size(); ++i) {
      last_position.push_back(w.position(i));
      last_orientation.push_back(w.orientation(i));
    }
  };
  snapshot();
  for (int step = 1; step <= max_steps; ++step) {
    stats.max_penetration_m = std::max(stats.max_penetration_m, w.physicsStep());
    stats.sim_s = step * config_.step_s;
    bool removed_any = false;
    for (std::size_t i = w.pile.size(); i-- > 0;) {
      if (!w.bodyIsSane(i)) {
        stats.exploded = true;
        refreshState();
        return stats;
      }
      if (w.isGone(i)) {
        const Eigen::Vector3d at = w.position(i);
        spdlog::debug("item '{}' left the crate at {:.3f} {:.3f} {:.3f} after {:.3f} s", catalog_.items[static_cast<std::size_t>(w.pile[i].item_id)].name, at.x(), at.y(), at.z(), step * config_.step_s);
        fell_out_during_settle_.push_back(w.pile[i].item_id);
        w.removeSlot(i);
        removed_any = true;
      }
    }
    if (removed_any) {
      snapshot();
      continue;
    }
    if (step % steps_per_check != 0) continue;
    bool at_rest = true;
    for (std::size_t i = 0; i < w.pile.size() && at_rest; ++i) {
      if (!dBodyIsEnabled(w.pile[i].body)) continue;
      const bool turned_little =
          config_.settle_quaternion_component_tolerance > 0.0
              ? largestComponentChange(w.orientation(i), last_orientation[i]) < config_.settle_quaternion_component_tolerance
              : angleBetween(w.orientation(i), last_orientation[i]) < config_.settle_angle_tolerance_rad;
      at_rest = (w.position(i) - last_position[i]).norm() < config_.settle_position_tolerance_m && turned_little;
    }
    if (at_rest && step >= min_steps) {
      refreshState();
      return stats;
    }
    snapshot();
  }
  stats.hit_cap = true;
  spdlog::info("episode {} step {}: settling stopped at the {:.2f} s cap before static equilibrium", state_.episode_id,
               state_.step_index, config_.settle_cap_s);
  refreshState();
  return stats;
}

void PileSim::seedPhysics(std::uint64_t salt) {
  dRandSetSeed(static_cast<unsigned long>(splitmix64(seed_ ^ splitmix64(salt)) & 0x7fffffffUL));
}

void PileSim::beginEpisode(std::uint64_t seed, std::int64_t episode_id) {
  world_->clearPile();
  seed_ = splitmix64(seed ^ splitmix64(static_cast<std::uint64_t>(episode_id) + 0x5eedULL));
  rng_.seed(seed_);
  reset_stats_ = ResetStats{};
  fell_out_during_settle_.clear();
  done_ = false;
  actions_without_removal_ = 0;
  state_ = PileState{};
  state_.episode_id = episode_id;
}

std::vector<int> PileSim::shuffledItemOrder() {
  std::vector<int> order(catalog_.items.size());
  std::iota(order.begin(), order.end(), 0);
  // Fisher-Yates with our own draws (std::shuffle's algorithm is not specified).
  for (std::size_t i = order.size(); i > 1; --i) {
    const std::size_t j = static_cast<std::size_t>(rng_() % i);
    std::swap(order[i - 1], order[j]);
  }
  return order;
}

PileSim::DropPose PileSim::drawDropPose(int item_id) {
  World& w = *world_;
  const double rim_z = config_.crate.inner_size_m;
  double pile_top = 0.0;
  for (std::size_t i = 0; i < w.pile.size(); ++i) pile_top = std::max(pile_top, w.bounds(i).max().z());
  // A random orientation whose footprint fits inside the walls (a few draws at most),
  // then a jittered position moved inwards until the footprint clears the walls.
  const CompiledItem& shape = w.compiled[static_cast<std::size_t>(item_id)];
  const double half_inner = config_.crate.inner_size_m / 2 - 0.001;
  auto draw_rotation = [&] { return config_.drop_euler_angles ? eulerRotation(rng_) : uniformRotation(rng_); };
  Eigen::Quaterniond q = draw_rotation();
  Eigen::AlignedBox3d box = rotatedBounds(shape, q);
  for (int tries = 0; tries < 20 && (box.sizes().x() > 2 * half_inner || box.sizes().y() > 2 * half_inner); ++tries) {
    q = draw_rotation();
    box = rotatedBounds(shape, q);
  }
  Eigen::Vector3d p(uniform(rng_, -config_.drop_jitter_m, config_.drop_jitter_m),
                    uniform(rng_, -config_.drop_jitter_m, config_.drop_jitter_m),
                    config_.drop_height_m + uniform(rng_, -config_.drop_jitter_m, config_.drop_jitter_m));
  for (int k = 0; k < 2; ++k) {
    const double lo = -half_inner - box.min()[k], hi = half_inner - box.max()[k];
    p[k] = lo <= hi ? std::clamp(p[k], lo, hi) : 0.5 * (lo + hi);
  }
  p.z() = std::max({p.z(), rim_z + 0.005 - box.min().z(), pile_top + 0.005 - box.min().z()});
  // Free fall is done in closed form: the item starts 1 cm above the highest thing under its
  // footprint with the speed it gains falling from the drop point (v = sqrt(2 g h); air and
  // ODE's tiny damping left out), so no steps are spent in the air - same path, ~0.2 s less
  // simulated time per drop. Nothing moves meanwhile: the pile below is at rest.
  double support_z = 0.0;
  for (std::size_t i = 0; i < w.pile.size(); ++i) {
    const Eigen::AlignedBox3d other = w.bounds(i);
    const bool overlaps = other.min().x() < p.x() + box.max().x() && other.max().x() > p.x() + box.min().x() &&
                          other.min().y() < p.y() + box.max().y() && other.max().y() > p.y() + box.min().y();
    if (overlaps) support_z = std::max(support_z, other.max().z());
  }
  const double fall_m = std::max(0.0, p.z() + box.min().z() - (support_z + kDropStartGap_m));
  p.z() -= fall_m;
  spdlog::debug("drop '{}' at {:.3f} {:.3f} {:.3f}, footprint x [{:.3f}, {:.3f}] y [{:.3f}, {:.3f}] z [{:.3f}, {:.3f}]",
                catalog_.items[static_cast<std::size_t>(item_id)].name, p.x(), p.y(), p.z(), p.x() + box.min().x(),
                p.x() + box.max().x(), p.y() + box.min().y(), p.y() + box.max().y(), p.z() + box.min().z(),
                p.z() + box.max().z());
  return {p, q, std::sqrt(2.0 * config_.gravity_m_s2 * fall_m)};
}

bool PileSim::dropItem(int item_id, int attempt, std::int64_t episode_id) {
  World& w = *world_;
  const ItemModel& model = catalog_.items[static_cast<std::size_t>(item_id)];
  const double friction = model.friction >= 0.0 ? model.friction : uniform(rng_, config_.friction_min, config_.friction_max);
  const DropPose pose = drawDropPose(item_id);
  w.addItem(item_id, model, pose.position_m, pose.orientation, friction);
  dBodySetLinearVel(w.pile.back().body, 0, 0, -pose.impact_speed_m_s);
  // The resting pile stays asleep; ODE wakes every body the falling item touches.
  seedPhysics(static_cast<std::uint64_t>(attempt));
  fell_out_during_settle_.clear();
  const SettleStats stats = settle();
  reset_stats_.drops.push_back(stats);
  if (stats.exploded) {
    reset_stats_.exploded = true;
    spdlog::warn("episode {}: physics exploded while dropping item '{}'; episode ended", episode_id, model.name);
    return false;
  }
  removeItemsOutsideCrate(episode_id);
  return true;
}

void PileSim::removeItemsOutsideCrate(std::int64_t episode_id) {
  World& w = *world_;
  // Items that bounced out of the crate are not part of the pile.
  for (std::size_t i = w.pile.size(); i-- > 0;) {
    if (w.isOutsideCrate(i)) {
      const Eigen::Vector3d at = w.position(i);
      spdlog::debug("episode {}: item '{}' left the crate while dropping (at {:.3f} {:.3f} {:.3f})", episode_id,
                    catalog_.items[static_cast<std::size_t>(w.pile[i].item_id)].name, at.x(), at.y(), at.z());
      fell_out_during_settle_.push_back(w.pile[i].item_id);
      w.removeSlot(i);
    }
  }
  for (int id : fell_out_during_settle_) {
    spdlog::debug("episode {}: item '{}' lost while dropping", episode_id, catalog_.items[static_cast<std::size_t>(id)].name);
  }
  reset_stats_.items_lost += static_cast<int>(fell_out_during_settle_.size());
}

// Pipeline: clear the pile and seed -> a random item order -> drop items one at a time
// (pose, settle, remove what bounced out) until the pile is full -> the state.
const PileState& PileSim::reset(std::uint64_t seed, std::int64_t episode_id) {
  beginEpisode(seed, episode_id);
  const std::vector<int> order = shuffledItemOrder();
  std::size_t next = 0;
  int attempts = 0;
  const int max_attempts = config_.items_per_episode + 5;  // replace items that bounce out
  while (static_cast<int>(world_->pile.size()) < config_.items_per_episode && next < order.size() &&
         attempts < max_attempts) {
    ++attempts;
    if (!dropItem(order[next++], attempts, episode_id)) break;
  }
  fell_out_during_settle_.clear();
  refreshState();
  if (reset_stats_.exploded || world_->pile.empty()) done_ = true;
  return state_;
}

void PileSim::placeItems(const std::vector<ItemPose>& items, std::int64_t episode_id) {
  World& w = *world_;
  w.clearPile();
  seed_ = splitmix64(static_cast<std::uint64_t>(episode_id) + 0x91aceULL);
  rng_.seed(seed_);
  reset_stats_ = ResetStats{};
  fell_out_during_settle_.clear();
  done_ = items.empty();
  actions_without_removal_ = 0;
  state_ = PileState{};
  state_.episode_id = episode_id;
  for (const ItemPose& item : items) {
    if (item.item_id < 0 || item.item_id >= static_cast<int>(catalog_.items.size())) {
      throw std::invalid_argument(fmt::format("placeItems: item id {} is not in the catalog (size {})", item.item_id, catalog_.items.size()));
    }
    const double qn = item.orientation.norm();
    if (!crateWorkspace(config_.crate).contains(item.position_m) || !(std::abs(qn - 1.0) < 1e-3)) {
      throw std::invalid_argument(fmt::format("placeItems: item {} at ({}, {}, {}) m with a quaternion of norm {} is not "
                                              "a unit-quaternion pose inside the crate's workspace",
                                              item.item_id, item.position_m.x(), item.position_m.y(), item.position_m.z(), qn));
    }
    const ItemModel& model = catalog_.items[static_cast<std::size_t>(item.item_id)];
    w.addItem(item.item_id, model, item.position_m, item.orientation,
              model.friction >= 0.0 ? model.friction : 0.5 * (config_.friction_min + config_.friction_max));
  }
  refreshState();
}

void PileSim::refreshState() {
  World& w = *world_;
  state_.items.clear();
  for (std::size_t i = 0; i < w.pile.size(); ++i) {
    state_.items.push_back(ItemPose{w.pile[i].item_id, w.position(i), w.orientation(i)});
  }
}

std::size_t PileSim::validateAction(const GraspAction& action) const {
  const World& w = *world_;
  if (done_) throw InvalidAction(fmt::format("episode {} is over: no further action is accepted", state_.episode_id));
  const double fields[] = {action.x_m, action.y_m, action.theta_rad, action.depth_m, action.p_grasp};
  for (double f : fields) {
    if (!std::isfinite(f)) throw InvalidAction(fmt::format("action for item {} has a non-finite field ({})", action.item_id, f));
  }
  const Eigen::AlignedBox3d workspace = crateWorkspace(config_.crate);
  if (action.kind != GraspAction::Kind::NoCandidate &&
      !workspace.contains(Eigen::Vector3d(action.x_m, action.y_m, action.depth_m))) {
    throw InvalidAction(fmt::format("action for item {} at ({}, {}, {}) m is outside the crate's workspace (x, y in "
                                    "[{:.4g}, {:.4g}], z in [{:.4g}, {:.4g}] m)",
                                    action.item_id, action.x_m, action.y_m, action.depth_m, workspace.min().x(),
                                    workspace.max().x(), workspace.min().z(), workspace.max().z()));
  }
  if (action.kind == GraspAction::Kind::Grasp && (action.p_grasp < 0.0 || action.p_grasp > 1.0)) {
    throw InvalidAction(fmt::format("action p_grasp = {} is outside [0, 1]", action.p_grasp));
  }
  if (action.kind == GraspAction::Kind::Push) {
    const Eigen::Vector3d& d = action.push_direction;
    if (!d.allFinite() || std::abs(d.norm() - 1.0) > 1e-6 || std::abs(d.z()) > 1e-6) {
      throw InvalidAction(fmt::format("push direction ({}, {}, {}) of item {} is not a horizontal unit vector", d.x(),
                                      d.y(), d.z(), action.item_id));
    }
    if (!(action.push_length_m > 0.0) || !(action.push_length_m <= kMaxPushLength_m)) {
      throw InvalidAction(fmt::format("push length {} m of item {} is outside (0, {}]", action.push_length_m,
                                      action.item_id, kMaxPushLength_m));
    }
    const double qn = action.gripper_orientation.norm();
    if (!action.gripper_orientation.coeffs().allFinite() || std::abs(qn - 1.0) > 1e-6) {
      throw InvalidAction(fmt::format("push of item {}: gripper orientation has norm {}, not a unit quaternion",
                                      action.item_id, qn));
    }
  }
  std::size_t target_slot = w.pile.size();
  if (action.kind != GraspAction::Kind::NoCandidate) {
    for (std::size_t i = 0; i < w.pile.size(); ++i) {
      if (w.pile[i].item_id == action.item_id) target_slot = i;
    }
    if (target_slot == w.pile.size()) {
      throw InvalidAction(fmt::format("action names item {} which is not in the crate", action.item_id));
    }
  }
  return target_slot;
}

void PileSim::settleAfter(SettleStats& stats) {
  const SettleStats after = settle();
  stats.sim_s += after.sim_s;
  stats.hit_cap = after.hit_cap;
  stats.exploded = after.exploded;
  stats.max_penetration_m = std::max(stats.max_penetration_m, after.max_penetration_m);
}

void PileSim::pushStep(const GraspAction& action, StepResult& result) {
  fell_out_during_settle_.clear();
  pushAlong(action, result.settle);
  if (!result.settle.exploded) settleAfter(result.settle);
  collectFallen(result);
  ++actions_without_removal_;
}

void PileSim::graspStep(const GraspAction& action, std::size_t target_slot, StepResult& result) {
  World& w = *world_;
  result.grasp_succeeded = action.kind == GraspAction::Kind::OracleRemove || uniform(rng_, 0.0, 1.0) < action.p_grasp;
  if (!result.grasp_succeeded) {
    ++actions_without_removal_;
    return;
  }
  actions_without_removal_ = 0;
  fell_out_during_settle_.clear();
  result.target_was_stuck = w.crateContactDepth(target_slot) > config_.stuck_penetration_m;
  if (!result.target_was_stuck) liftOut(target_slot, result.settle);
  for (std::size_t i = 0; i < w.pile.size(); ++i) {
    if (w.pile[i].item_id == action.item_id) {
      w.removeSlot(i);
      break;
    }
  }
  result.removed_ids.push_back(action.item_id);
  result.reward += config_.reward_removed;
  if (!result.settle.exploded) {
    // A deleted (stuck) item vanishes from under what rested on it: wake everything. After a
    // lift, what it moved is awake already and the rest is at rest.
    if (result.target_was_stuck) w.enableAll();
    settleAfter(result.settle);
  }
  collectFallen(result);
}

StepResult PileSim::step(const GraspAction& action) {
  const std::size_t target_slot = validateAction(action);
  StepResult result;
  result.action_kind = action.kind;
  result.target_item_id = action.item_id;
  seedPhysics(0x57e9ULL + static_cast<std::uint64_t>(state_.step_index));
  if (action.kind == GraspAction::Kind::NoCandidate) {
    done_ = true;
    result.done = true;
    result.termination = Termination::NoCandidate;
    ++state_.step_index;
    return result;
  }
  if (action.kind == GraspAction::Kind::Push) {
    pushStep(action, result);
  } else {
    graspStep(action, target_slot, result);
  }
  return finishStep(result);
}

void PileSim::collectFallen(StepResult& result) {
  World& w = *world_;
  for (std::size_t i = w.pile.size(); i-- > 0;) {
    if (w.isOutsideCrate(i)) {
      fell_out_during_settle_.push_back(w.pile[i].item_id);
      w.removeSlot(i);
    }
  }
  result.fell_out_ids = fell_out_during_settle_;
  fell_out_during_settle_.clear();
  result.reward += config_.reward_fell_out * static_cast<double>(result.fell_out_ids.size());
}

StepResult PileSim::finishStep(StepResult& result) {
  World& w = *world_;
  // Defence in depth: nothing non-finite leaves a step (the loops check velocities as they go).
  for (std::size_t i = 0; i < w.pile.size() && !result.settle.exploded; ++i) {
    if (!w.poseIsFinite(i)) result.settle.exploded = true;
  }
  ++state_.step_index;
  refreshState();
  if (result.settle.exploded) {
    spdlog::warn("episode {} step {}: physics exploded; episode ended", state_.episode_id, state_.step_index - 1);
    result.termination = Termination::PhysicsFailure;
  } else if (w.pile.empty()) {
    result.termination = Termination::CrateEmpty;
  } else if (actions_without_removal_ >= config_.max_actions_without_removal) {
    result.termination = Termination::NoRemovalStreak;
  } else if (state_.step_index >= config_.max_steps) {
    result.termination = Termination::StepLimit;
  }
  result.done = result.termination != Termination::NotDone;
  done_ = result.done;
  return result;
}

void PileSim::pushAlong(const GraspAction& action, SettleStats& stats) {
  World& w = *world_;
  w.addPusher(gripper_, Eigen::Vector3d(action.x_m, action.y_m, action.depth_m), action.gripper_orientation);
  const Eigen::Vector3d velocity = action.push_direction.normalized() * config_.push_speed_m_s;
  const int push_steps = static_cast<int>(std::ceil(action.push_length_m / (config_.push_speed_m_s * config_.step_s)));
  for (int step = 0; step < push_steps && !stats.exploded; ++step) {
    dBodySetLinearVel(w.pusher, velocity.x(), velocity.y(), velocity.z());
    dBodySetAngularVel(w.pusher, 0, 0, 0);
    const double depth = w.physicsStep();
    stats.max_penetration_m = std::max(stats.max_penetration_m, depth);
    stats.sim_s += config_.step_s;
    // A jam: what the gripper drives is pressed into the crate or another item deeper than the
    // solver resolves. A real push stops at its force limit; the kinematic gripper stops here.
    if (depth > config_.push_stop_penetration_m) break;
    for (std::size_t i = w.pile.size(); i-- > 0;) {
      if (!w.bodyIsSane(i)) {
        stats.exploded = true;
        break;
      }
      if (w.isGone(i)) {
        fell_out_during_settle_.push_back(w.pile[i].item_id);
        w.removeSlot(i);
      }
    }
  }
  w.removePusher();
  // What the push left moving settles; the rest of the pile stays asleep.
}

void PileSim::liftOut(std::size_t slot, SettleStats& stats) {
  World& w = *world_;
  dBodyID body = w.pile[slot].body;
  const dSpaceID lifted_space = w.pile[slot].space;  // stays valid while other slots are removed
  // Only what the lift touches wakes up (nearCallback), and what that touches (ODE's islands);
  // the rest of the pile stays asleep.
  dBodyEnable(body);
  dBodySetKinematic(body);
  w.lifted = body;
  const double distance = std::max(0.0, config_.lift_height_m - w.position(slot).z());
  const int lift_steps = static_cast<int>(std::ceil(distance / (config_.lift_speed_m_s * config_.step_s)));
  const int clear_steps_to_stop = std::max(1, static_cast<int>(std::lround(kLiftClearInterval_s / config_.step_s)));
  int clear_steps = 0;
  for (int step = 0; step < lift_steps; ++step) {
    dBodySetLinearVel(body, 0, 0, config_.lift_speed_m_s);
    dBodySetAngularVel(body, 0, 0, 0);
    stats.max_penetration_m = std::max(stats.max_penetration_m, w.physicsStep());
    stats.sim_s += config_.step_s;
    double others_top_z = -std::numeric_limits<double>::infinity();
    for (std::size_t i = w.pile.size(); i-- > 0;) {
      if (w.pile[i].body == body) continue;
      if (!w.bodyIsSane(i)) {
        stats.exploded = true;
        w.lifted = nullptr;
        return;
      }
      if (w.isGone(i)) {
        fell_out_during_settle_.push_back(w.pile[i].item_id);
        w.removeSlot(i);
        continue;
      }
      others_top_z = std::max(others_top_z, w.bounds(i).max().z());
    }
    // Once the item has touched nothing for a while and hangs above everything else, the rest
    // of the lift cannot change the pile (nothing rides on it, nothing is above it): stop.
    const bool clear = w.lifted_contacts == 0 && World::spaceBounds(lifted_space).min().z() > others_top_z + kLiftClearance_m;
    clear_steps = clear ? clear_steps + 1 : 0;
    if (clear_steps >= clear_steps_to_stop) break;
  }
  w.lifted = nullptr;
}

/// Fault injection for tests (see pile_sim.hpp): wakes every item and throws it upwards.
void PileSim::injectVelocityForTesting(double speed_m_s) {
  for (World::PileBody& b : world_->pile) {
    dBodyEnable(b.body);
    dBodySetLinearVel(b.body, 0, 0, speed_m_s);
  }
}

}  // namespace deepbin
