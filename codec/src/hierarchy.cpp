// Names of the hierarchy's options, shared by the builder, the file format and the refiner.
#include "lodglobe/hierarchy.hpp"

namespace lodglobe {

const char* to_string(CostKind c) {
  switch (c) {
    case CostKind::paper: return "paper";
    case CostKind::detail: return "detail";
    case CostKind::l2: return "l2";
  }
  return "?";
}
CostKind parse_cost(const std::string& s) {
  if (s == "paper") return CostKind::paper;
  if (s == "detail") return CostKind::detail;
  if (s == "l2") return CostKind::l2;
  throw InputError("unknown cost '" + s + "'; expected paper, detail or l2");
}
const char* to_string(CostRefresh r) { return r == CostRefresh::eager ? "eager" : "lazy"; }
CostRefresh parse_cost_refresh(const std::string& s) {
  if (s == "eager") return CostRefresh::eager;
  if (s == "lazy") return CostRefresh::lazy;
  throw InputError("unknown cost refresh '" + s + "'; expected eager or lazy");
}
const char* to_string(LockMode m) { return m == LockMode::strict ? "strict" : "tiered"; }
LockMode parse_lock_mode(const std::string& s) {
  if (s == "strict") return LockMode::strict;
  if (s == "tiered") return LockMode::tiered;
  throw InputError("unknown lock mode '" + s + "'; expected strict or tiered");
}

}  // namespace lodglobe
