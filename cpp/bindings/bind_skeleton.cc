// Bindings of skeleton.h and dof_map.h.
#include <pybind11/stl.h>

#include "motionrecon/skeleton.h"
#include "numpy_util.h"

namespace motionrecon::bindings {
namespace {

using SkeletonHolder = std::shared_ptr<Skeleton>;

SkeletonHolder Share(Skeleton s) { return std::make_shared<Skeleton>(std::move(s)); }

std::vector<Vec3> Offsets(const py::handle& obj, const char* name, py::ssize_t n) {
  return ToVec3s(AsArray(obj, name, {n, 3}, "offsets in metres"));
}

}  // namespace

void BindSkeleton(py::module_& m) {
  py::class_<DofMap>(m, "DofMap", R"doc(
Which rotations (and whether the root translation) are solver unknowns.

The DOF vector is [root translation (3, if root_translation)] followed by
theta_j for every joint with axes, in joint order; a pose is
q_j = q_j_base * exp(B_j theta_j), root = root_base + t, with the axes B_j in
the joint's own local frame.)doc")
      .def(py::init([](bool root_translation, const std::vector<py::object>& axes) {
             std::vector<std::vector<Vec3>> a;
             for (size_t j = 0; j < axes.size(); ++j) {
               if (axes[j].is_none()) {
                 a.emplace_back();
                 continue;
               }
               const std::string name = "axes[" + std::to_string(j) + "]";
               Array arr = AsArray(axes[j], name.c_str(), {-1, 3}, "unit axes");
               a.push_back(ToVec3s(arr));
             }
             return DofMap(root_translation, std::move(a));
           }),
           py::arg("root_translation"), py::arg("axes"),
           "axes[j]: (k_j, 3) array of joint j's axes (k_j = 0..3) or None for a fixed joint.")
      .def_property_readonly("root_translation", &DofMap::root_translation)
      .def_property_readonly("num_dofs", &DofMap::num_dofs)
      .def_property_readonly("num_joints", &DofMap::num_joints)
      .def_property_readonly(
          "joint_dofs",
          [](const DofMap& d) {
            py::array_t<int> out(d.num_joints());
            for (int j = 0; j < d.num_joints(); ++j) out.mutable_data()[j] = d.joint_dofs(j);
            return out;
          },
          "(J,) number of rotational DOF per joint.")
      .def_property_readonly(
          "joint_offsets",
          [](const DofMap& d) {
            py::array_t<int> out(d.num_joints());
            for (int j = 0; j < d.num_joints(); ++j) {
              out.mutable_data()[j] = d.joint_dofs(j) ? d.joint_offset(j) : -1;
            }
            return out;
          },
          "(J,) index of each joint's first DOF in the DOF vector (-1 if none).")
      .def(
          "axes",
          [](const DofMap& d, int j) {
            if (j < 0 || j >= d.num_joints()) {
              throw InvalidArgument("DofMap.axes: joint " + std::to_string(j) + " is outside 0.." +
                                    std::to_string(d.num_joints() - 1));
            }
            const auto& a = d.axes(j);
            return Vec3sToArray(a.data(), a.size(), {static_cast<py::ssize_t>(a.size()), 3});
          },
          py::arg("joint"), "(k, 3) unit axes of a joint, in its local frame.")
      .def("describe", &DofMap::Describe, py::arg("joint_names"));

  py::class_<SegmentMass>(m, "SegmentMass", "A body segment's mass lumped at its centre of mass.")
      .def_readonly("name", &SegmentMass::name)
      .def_readonly("joint", &SegmentMass::joint, "Joint whose frame the centre moves with.")
      .def_property_readonly(
          "local_com", [](const SegmentMass& s) { return Vec3sToArray(&s.local_com, 1, {3}); },
          "(3,) centre of mass in the joint's frame, metres.")
      .def_readonly("fraction", &SegmentMass::fraction, "Share of the whole body mass.");

  py::class_<Skeleton, SkeletonHolder>(m, "Skeleton", R"doc(
An immutable articulated skeleton: joints (0 = root, parents first), rest
offsets in metres in the parent's frame, BVH channels, End Sites, the DOF map
and segment masses. Points are the joints followed by the End Sites.)doc")
      .def(py::init([](const std::vector<std::string>& names, const std::vector<int>& parents,
                       const py::object& offsets, const std::vector<std::vector<std::string>>& channels,
                       const std::vector<std::string>& end_site_names,
                       const std::vector<int>& end_site_parents, const py::object& end_site_offsets) {
             const auto n = static_cast<py::ssize_t>(names.size());
             if (parents.size() != names.size() || (!channels.empty() && channels.size() != names.size())) {
               throw InvalidArgument("names, parents and channels must have one entry per joint");
             }
             const auto ne = static_cast<py::ssize_t>(end_site_names.size());
             if (end_site_parents.size() != end_site_names.size()) {
               throw InvalidArgument("end_site_names and end_site_parents must have the same length");
             }
             const auto off = Offsets(offsets, "offsets", n);
             std::vector<Vec3> eoff;
             if (ne > 0) eoff = Offsets(end_site_offsets, "end_site_offsets", ne);
             std::vector<JointSpec> joints(n);
             for (py::ssize_t j = 0; j < n; ++j) {
               joints[j] = {names[j], parents[j], off[j], {}};
               if (!channels.empty()) {
                 for (const auto& c : channels[j]) {
                   Channel ch;
                   if (!ParseChannelName(c, &ch)) {
                     throw InvalidArgument(
                         "channels[" + std::to_string(j) + "]: unknown channel '" + c +
                         "'; use Xposition Yposition Zposition Xrotation Yrotation Zrotation");
                   }
                   joints[j].channels.push_back(ch);
                 }
               } else {
                 joints[j].channels = {Channel::kZrotation, Channel::kYrotation, Channel::kXrotation};
                 if (j == 0) {
                   joints[j].channels.insert(joints[j].channels.begin(),
                                             {Channel::kXposition, Channel::kYposition, Channel::kZposition});
                 }
               }
             }
             std::vector<EndSite> ends(ne);
             for (py::ssize_t e = 0; e < ne; ++e) ends[e] = {end_site_names[e], end_site_parents[e], eoff[e]};
             return Share(Skeleton(std::move(joints), std::move(ends)));
           }),
           py::arg("names"), py::arg("parents"), py::arg("offsets"),
           py::arg("channels") = std::vector<std::vector<std::string>>{},
           py::arg("end_site_names") = std::vector<std::string>{},
           py::arg("end_site_parents") = std::vector<int>{}, py::arg("end_site_offsets") = py::none(),
           "Build a skeleton; channels default to the CMU layout (root XYZ position + ZYX rotation).")
      .def_property_readonly("num_joints", &Skeleton::num_joints)
      .def_property_readonly("num_end_sites", &Skeleton::num_end_sites)
      .def_property_readonly("num_points", &Skeleton::num_points)
      .def_property_readonly("joint_names",
                             [](const Skeleton& s) {
                               std::vector<std::string> out;
                               for (const auto& j : s.joints()) out.push_back(j.name);
                               return out;
                             })
      .def_property_readonly(
          "point_names",
          [](const Skeleton& s) {
            std::vector<std::string> out;
            for (int p = 0; p < s.num_points(); ++p) out.push_back(s.point_name(p));
            return out;
          },
          "Names of the joints, then of the End Sites ('<parent>_End').")
      .def_property_readonly(
          "parents",
          [](const Skeleton& s) {
            py::array_t<int> out(s.num_joints());
            for (int j = 0; j < s.num_joints(); ++j) out.mutable_data()[j] = s.parent(j);
            return out;
          },
          "(J,) parent index of each joint, -1 for the root.")
      .def_property_readonly(
          "offsets",
          [](const Skeleton& s) {
            std::vector<Vec3> o;
            for (const auto& j : s.joints()) o.push_back(j.offset);
            return Vec3sToArray(o.data(), o.size(), {s.num_joints(), 3});
          },
          "(J, 3) rest offsets, metres, in the parent's frame.")
      .def_property_readonly(
          "channels",
          [](const Skeleton& s) {
            std::vector<std::vector<std::string>> out;
            for (const auto& j : s.joints()) {
              out.emplace_back();
              for (Channel c : j.channels) out.back().push_back(ChannelName(c));
            }
            return out;
          },
          "BVH channel names of each joint, in file order.")
      .def_property_readonly("end_site_names",
                             [](const Skeleton& s) {
                               std::vector<std::string> out;
                               for (const auto& e : s.end_sites()) out.push_back(e.name);
                               return out;
                             })
      .def_property_readonly("end_site_parents",
                             [](const Skeleton& s) {
                               py::array_t<int> out(s.num_end_sites());
                               for (int e = 0; e < s.num_end_sites(); ++e)
                                 out.mutable_data()[e] = s.end_site(e).parent;
                               return out;
                             })
      .def_property_readonly(
          "end_site_offsets",
          [](const Skeleton& s) {
            std::vector<Vec3> o;
            for (const auto& e : s.end_sites()) o.push_back(e.offset);
            return Vec3sToArray(o.data(), o.size(), {s.num_end_sites(), 3});
          },
          "(E, 3) End Site offsets, metres, in the parent joint's frame.")
      .def_property_readonly("dof_map", &Skeleton::dof_map)
      .def_property_readonly("segment_masses", &Skeleton::segment_masses)
      .def_property_readonly("file_unit", &Skeleton::file_unit, "Metres per unit of the source file.")
      .def_property_readonly("file_z_up", &Skeleton::file_z_up,
                             "Whether the source file was Z-up (read turned Y-up; written back Z-up).")
      .def_property_readonly("is_cmu", [](const Skeleton& s) { return IsCmuSkeleton(s); })
      .def("joint_index", &Skeleton::JointIndex, py::arg("name"))
      .def("point_index", &Skeleton::PointIndex, py::arg("name"))
      .def(
          "rest_positions",
          [](const Skeleton& s) {
            const auto p = s.RestPositions();
            return Vec3sToArray(p.data(), p.size(), {s.num_points(), 3});
          },
          "(P, 3) positions of all points in the rest pose (identity rotations, root at the origin).")
      .def(
          "with_dof_map", [](const Skeleton& s, const DofMap& d) { return Share(s.WithDofMap(d)); },
          py::arg("dof_map"), "A new skeleton with another DOF map.")
      .def(
          "with_file_z_up", [](const Skeleton& s, bool z_up) { return Share(s.WithFileZUp(z_up)); },
          py::arg("z_up"),
          "A new skeleton marked as read from a Z-up file (or not): the writer turns it back Z-up.")
      .def(
          "with_de_leva_masses",
          [](const Skeleton& s, const std::unordered_map<std::string, std::string>& names) {
            return Share(s.WithSegmentMasses(DeLevaSegmentMasses(s, names)));
          },
          py::arg("names"),
          "A new skeleton with de Leva's segment masses (docs/anthropometry.md) on its points: names maps "
          "the CMU point names of the table (Head, Head_End, Neck, Spine, LeftUpLeg, LeftLeg, LeftFoot, "
          "LeftToeBase_End, LeftArm, LeftForeArm, LeftHand, LeftFingerBase, LeftHandIndex1, and the Right "
          "ones) to this skeleton's; a name without an entry is looked up as it is.")
      .def(
          "scaled", [](const Skeleton& s, double f) { return Share(s.Scaled(f)); }, py::arg("factor"),
          "A new skeleton with every length multiplied by factor.")
      .def(
          "with_offsets",
          [](const Skeleton& s, const py::object& jo, const py::object& eo) {
            return Share(s.WithOffsets(Offsets(jo, "joint_offsets", s.num_joints()),
                                       s.num_end_sites() ? Offsets(eo, "end_site_offsets", s.num_end_sites())
                                                         : std::vector<Vec3>{}));
          },
          py::arg("joint_offsets"), py::arg("end_site_offsets"),
          "A new skeleton of the same topology with other rest offsets (metres).")
      .def("same_topology", &Skeleton::SameTopology, py::arg("other"))
      .def("__repr__", [](const Skeleton& s) {
        return "<motionrecon.Skeleton " + std::to_string(s.num_joints()) + " joints, " +
               std::to_string(s.num_end_sites()) + " End Sites, " + std::to_string(s.dof_map().num_dofs()) +
               " DOF>";
      });
}

}  // namespace motionrecon::bindings
