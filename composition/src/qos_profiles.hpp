// pbd — the QoS that decides matching, from a Fast DDS XML profiles file (parsed with tinyxml2) or from a
// port's QosSpec, and the DDS request/offer compatibility rules between a writer and a reader.
#pragma once

#include <pbd/component.hpp>

#include <map>
#include <string>
#include <vector>

namespace pbd::qos {

/// The matching-relevant QoS of one endpoint, each policy with where it came from.
struct MatchQos {
  bool reliable = false;                ///< RELIABLE (else BEST_EFFORT)
  int durability = 0;                   ///< 0 VOLATILE, 1 TRANSIENT_LOCAL, 2 TRANSIENT, 3 PERSISTENT
  double deadline_s = 0;                ///< 0: infinite [s]
  bool exclusive = false;               ///< EXCLUSIVE ownership (else SHARED)
  std::vector<std::string> representations;   ///< writer: offers the first; reader: accepts any; empty: XCDR1
  std::string origin;                   ///< "preset `reliable volatile keep-last 10`" / "profile `x` (FILE:LINE)"
  std::map<std::string, int> lines;     ///< policy → line in the XML file where it was set
};

/// One <data_writer>/<data_reader> (or <publisher>/<subscriber>) profile.
struct Profile {
  std::string name;
  bool writer = false;
  int line = 0;
  MatchQos qos;                         ///< Fast DDS's XML defaults where the profile sets nothing
};

/// Every profile of a file, by name, and the problems found (each "FILE:LINE: message").
struct ProfileFile {
  std::string file;
  std::map<std::string, Profile> endpoints;   ///< data writer / reader profiles
  std::vector<std::string> names;             ///< every profile_name (participant ones too)
  std::vector<std::string> errors;
};
ProfileFile parse_profiles(const std::string& file);

/// The QoS a port gets from its declared preset (what the runtime sets without a profile).
MatchQos from_spec(const QosSpec& q);

/// Why a writer with `w` and a reader with `r` cannot match (DDS request/offer rules for reliability,
/// durability, deadline, ownership and data representation); empty when they can. One line per policy.
std::vector<std::string> incompatibilities(const MatchQos& w, const MatchQos& r);

}  // namespace pbd::qos
