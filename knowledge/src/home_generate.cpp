// Plausible flats for testing chore in homes nobody tuned for (chore home generate): a
// rectangle split into rooms by walls with doorways, windows on outer walls, furniture along
// walls, a kitchen with a table and a mug, a tool storage with the three tools. Deterministic per
// seed: the 64-bit Mersenne Twister's outputs are standard, the reals drawn from them are ours.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "chore/home.hpp"

namespace chore::home {

using Eigen::Vector2d;
using Eigen::Vector3d;

namespace {

struct Rng {
  std::mt19937_64 g;
  explicit Rng(unsigned long long seed) : g(seed * 0x9E3779B97F4A7C15ull + 1) {}
  double u() { return static_cast<double>(g() >> 11) * 0x1.0p-53; }
  double range(double a, double b) { return a + (b - a) * u(); }
  int irange(int a, int b) { return a + static_cast<int>(std::min<double>(b - a, std::floor(u() * (b - a + 1)))); }
  double step(double a, double b, double q) { return std::round(range(a, b) / q) * q; }  // on a q grid
};

constexpr double kWall = 0.1;       // wall thickness [m]
constexpr double kMinRoom = 2.8;    // the smallest room's side [m]

struct Rect {
  double x0, y0, x1, y1;
  double w() const { return x1 - x0; }
  double d() const { return y1 - y0; }
  double area() const { return w() * d(); }
  bool overlaps(const Rect& o, double gap) const {
    return x0 < o.x1 + gap && o.x0 < x1 + gap && y0 < o.y1 + gap && o.y0 < y1 + gap;
  }
  bool inside(const Rect& o) const { return x0 >= o.x0 - 1e-9 && y0 >= o.y0 - 1e-9 && x1 <= o.x1 + 1e-9 && y1 <= o.y1 + 1e-9; }
};

struct Door {
  bool vertical;  // the wall runs along y (a split in x)
  double at;      // the wall's x (vertical) or y
  double a, b;    // the opening along the wall
};

struct Room {
  Rect r;  // the floor inside its walls
  std::string name;
};

double r2(double v) { return std::round(v * 100) / 100; }  // centimetres, for readable files
double r3(double v) { return std::round(v * 1000) / 1000; }  // millimetres
Vector3d r3(const Vector3d& v) { return Vector3d(r3(v.x()), r3(v.y()), r3(v.z())); }

Solid box(const std::string& name, const std::string& kind, double x0, double y0, double x1, double y1, double z0, double z1) {
  Solid s;
  s.name = name;
  s.kind = kind;
  s.center = r3(Vector3d(0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.5 * (z0 + z1)));
  s.size = r3(Vector3d(x1 - x0, y1 - y0, z1 - z0));
  return s;
}

}  // namespace

Home generate(const GenerateOptions& opt) {
  Rng rng(opt.seed);
  Home h;
  h.name = "generated_" + std::to_string(opt.seed);
  const double W = opt.width > 0 ? opt.width : rng.step(7.0, 12.0, 0.1);
  const double D = opt.depth > 0 ? opt.depth : rng.step(5.5, 9.0, 0.1);
  const int K = opt.rooms > 0 ? opt.rooms : rng.irange(2, 5);
  const double Hc = rng.step(2.4, 2.8, 0.05);  // ceiling height (walls reach it)
  h.min = Vector3d::Zero();
  h.max = Vector3d(W, D, Hc);
  h.resolution = 0.05;

  // ---- rooms: split the largest room that can be split, across its longer side, with a doorway
  std::vector<Room> rooms = {{{kWall, kWall, W - kWall, D - kWall}, ""}};
  std::vector<Door> doors;
  std::vector<Solid> walls = {box("south_wall", "wall", 0, 0, W, kWall, 0, Hc), box("north_wall", "wall", 0, D - kWall, W, D, 0, Hc),
                              box("west_wall", "wall", 0, 0, kWall, D, 0, Hc), box("east_wall", "wall", W - kWall, 0, W, D, 0, Hc)};
  // a split line must not end inside a doorway of a wall it meets
  auto endsInDoor = [&](bool vertical, double at, const Rect& r) {
    for (const Door& d : doors) {
      if (d.vertical == vertical) continue;
      // the new wall's ends lie on the room's sides: on the old wall when that wall is one of them
      const double lo = vertical ? r.y0 : r.x0, hi = vertical ? r.y1 : r.x1;
      const bool meets = std::abs(d.at - (lo - 0.5 * kWall)) < 1e-6 || std::abs(d.at - (hi + 0.5 * kWall)) < 1e-6;
      if (meets && at > d.a - 0.35 && at < d.b + 0.35) return true;
    }
    return false;
  };
  int wall_no = 0;
  while (static_cast<int>(rooms.size()) < K) {
    std::sort(rooms.begin(), rooms.end(), [](const Room& a, const Room& b) { return a.r.area() > b.r.area(); });
    bool split = false;
    for (size_t k = 0; k < rooms.size() && !split; ++k) {
      const Rect r = rooms[k].r;
      const bool vertical = r.w() >= r.d();  // split in x: the wall runs along y
      const double len = vertical ? r.w() : r.d();
      if (len < 2 * kMinRoom + kWall) continue;
      for (int attempt = 0; attempt < 12 && !split; ++attempt) {
        const double lo = (vertical ? r.x0 : r.y0) + kMinRoom + 0.5 * kWall, hi = (vertical ? r.x1 : r.y1) - kMinRoom - 0.5 * kWall;
        const double at = r2(rng.range(std::max(lo, (vertical ? r.x0 : r.y0) + 0.38 * len), std::min(hi, (vertical ? r.x0 : r.y0) + 0.62 * len)));
        if (at < lo || at > hi || endsInDoor(vertical, at, r)) continue;
        const double span0 = vertical ? r.y0 : r.x0, span1 = vertical ? r.y1 : r.x1;
        const double dw = r2(rng.range(1.6, 2.0));
        if (span1 - span0 < dw + 0.4) continue;
        const double a = r2(rng.range(span0 + 0.2, span1 - 0.2 - dw)), b = a + dw;
        doors.push_back({vertical, at, a, b});
        const std::string n = "inner_wall_" + std::to_string(++wall_no);
        const double t0 = at - 0.5 * kWall, t1 = at + 0.5 * kWall;
        if (a - span0 > 0.05)
          walls.push_back(vertical ? box(n + "a", "wall", t0, span0, t1, a, 0, Hc) : box(n + "a", "wall", span0, t0, a, t1, 0, Hc));
        if (span1 - b > 0.05)
          walls.push_back(vertical ? box(n + "b", "wall", t0, b, t1, span1, 0, Hc) : box(n + "b", "wall", b, t0, span1, t1, 0, Hc));
        Room r1 = rooms[k], r2b = rooms[k];
        if (vertical) r1.r.x1 = t0, r2b.r.x0 = t1;
        else r1.r.y1 = t0, r2b.r.y0 = t1;
        rooms[k] = r1;
        rooms.push_back(r2b);
        split = true;
      }
    }
    if (!split) break;  // no room is large enough for another split: fewer rooms than asked
  }
  std::sort(rooms.begin(), rooms.end(), [](const Room& a, const Room& b) { return a.r.area() > b.r.area(); });
  // the largest room is the living room, the next one the kitchen, then bedrooms
  for (size_t k = 0; k < rooms.size(); ++k)
    rooms[k].name = k == 0 ? "living" : k == 1 ? "kitchen" : "room" + std::to_string(k - 1);
  if (rooms.size() == 1) rooms[0].name = "living";
  const Room& living = rooms[0];
  const Room& kitchen = rooms.size() > 1 ? rooms[1] : rooms[0];
  h.solids = walls;
  for (const Door& d : doors) {
    Doorway dw;
    dw.name = "door_" + std::to_string(h.doorways.size() + 1);
    dw.width = d.b - d.a;
    dw.center = d.vertical ? Vector3d(d.at, 0.5 * (d.a + d.b), 0) : Vector3d(0.5 * (d.a + d.b), d.at, 0);
    h.doorways.push_back(dw);
  }

  // keep-out zones of the floor: before doorways (1.2 m each side) and windows (1.6 m)
  std::vector<Rect> keep_out;
  for (const Door& d : doors)
    keep_out.push_back(d.vertical ? Rect{d.at - 1.2, d.a - 0.1, d.at + 1.2, d.b + 0.1} : Rect{d.a - 0.1, d.at - 1.2, d.b + 0.1, d.at + 1.2});
  std::vector<Rect> placed;  // furniture footprints so far
  auto free = [&](const Rect& f, const Rect& room, double gap) {
    if (!f.inside(room)) return false;
    for (const Rect& k : keep_out)
      if (f.overlaps(k, 0)) return false;
    for (const Rect& p : placed)
      if (f.overlaps(p, gap)) return false;
    return true;
  };

  // ---- windows on the outer walls: at least one, in a room's stretch of an outer wall
  int win_no = 0;
  std::vector<std::pair<const Room*, int>> sides;  // (room, side: 0 south, 1 north, 2 west, 3 east) on the outside
  for (const Room& r : rooms) {
    if (std::abs(r.r.y0 - kWall) < 1e-6) sides.push_back({&r, 0});
    if (std::abs(r.r.y1 - (D - kWall)) < 1e-6) sides.push_back({&r, 1});
    if (std::abs(r.r.x0 - kWall) < 1e-6) sides.push_back({&r, 2});
    if (std::abs(r.r.x1 - (W - kWall)) < 1e-6) sides.push_back({&r, 3});
  }
  std::vector<int> order(sides.size());
  for (size_t k = 0; k < order.size(); ++k) order[k] = static_cast<int>(k);
  for (size_t k = order.size(); k > 1; --k) std::swap(order[k - 1], order[static_cast<size_t>(rng.irange(0, static_cast<int>(k) - 1))]);
  const int n_windows = std::min<int>(static_cast<int>(sides.size()), rng.irange(1, 3));
  for (int k = 0; k < static_cast<int>(order.size()) && win_no < n_windows; ++k) {
    const auto [room, side] = sides[static_cast<size_t>(order[static_cast<size_t>(k)])];
    const double w = r2(rng.range(0.8, 1.4)), ht = r2(rng.range(0.7, 1.1));
    const double zc = r2(rng.range(std::max(1.15, 0.5 * ht + 0.75), std::min(1.55, 2.05 - 0.5 * ht)));
    const bool along_x = side < 2;
    const double lo = (along_x ? room->r.x0 : room->r.y0) + 0.9 + 0.5 * w, hi = (along_x ? room->r.x1 : room->r.y1) - 0.9 - 0.5 * w;
    if (hi < lo) continue;
    const double c = r2(rng.range(lo, hi));
    Object o;
    o.cls = "window";
    o.name = room->name + "_window";
    for (int n = 2; h.object(o.name); ++n) o.name = room->name + "_window_" + std::to_string(n);
    o.description = "window in the " + std::string(side == 0 ? "south" : side == 1 ? "north" : side == 2 ? "west" : "east") +
                    " wall of the " + room->name + " room";
    o.size = Vector3d(w, ht, 0.02);
    if (side == 0) o.position = Vector3d(c, kWall, zc), o.normal = Vector3d(0, 1, 0), o.yaw = M_PI / 2;
    if (side == 1) o.position = Vector3d(c, D - kWall, zc), o.normal = Vector3d(0, -1, 0), o.yaw = -M_PI / 2;
    if (side == 2) o.position = Vector3d(kWall, c, zc), o.normal = Vector3d(1, 0, 0), o.yaw = 0;
    if (side == 3) o.position = Vector3d(W - kWall, c, zc), o.normal = Vector3d(-1, 0, 0), o.yaw = M_PI;
    // the robot stands before it: nothing there
    const Vector2d p = o.position.head<2>(), n = o.normal.head<2>();
    const Vector2d t(-n.y(), n.x());
    const Vector2d a = p - (0.5 * w + 0.6) * t, b = p + (0.5 * w + 0.6) * t + 1.8 * n;
    keep_out.push_back({std::min(a.x(), b.x()), std::min(a.y(), b.y()), std::max(a.x(), b.x()), std::max(a.y(), b.y())});
    h.objects.push_back(o);
    ++win_no;
  }

  // ---- the tool storage: a stand in a corner of a room (the living room's first), 10 cm from
  // its walls, open toward the room, out of the doorways' and windows' ways
  for (size_t ri = 0, placed_stand = 0; ri < rooms.size() && !placed_stand; ++ri) {
    const Room& r = rooms[ri];
    const int first = rng.irange(0, 3);
    for (int attempt = 0; attempt < 4; ++attempt) {
      const int corner = (first + attempt) % 4;
      const bool east = corner & 1, north = corner & 2;
      const double x0 = east ? r.r.x1 - 0.4 : r.r.x0 + 0.1, y0 = north ? r.r.y1 - 0.4 : r.r.y0 + 0.1;
      const Rect stand{x0, y0, x0 + 0.3, y0 + 0.3};
      // the robot takes the tools standing diagonally before it: no furniture there
      const Vector2d access(east ? -1 : 1, north ? -1 : 1);
      const Vector2d c(x0 + 0.15, y0 + 0.15), s = c + 1.0 * access.normalized();
      const Rect reach{std::min(c.x(), s.x()) - 0.7, std::min(c.y(), s.y()) - 0.7, std::max(c.x(), s.x()) + 0.7, std::max(c.y(), s.y()) + 0.7};
      if (!free(stand, r.r, 0.05)) continue;
      placed_stand = 1;
      h.solids.push_back(box("tool_rack", "furniture", stand.x0, stand.y0, stand.x1, stand.y1, 0, 1.0));
      placed.push_back(reach);
      Object o;
      o.name = "tool_storage";
      o.cls = "storage";
      o.description = "the stand where the tools hang, in a corner of the " + r.name + " room";
      o.position = r3(Vector3d(c.x(), c.y(), 0));
      o.size = Vector3d(0.6, 0.6, 1.0);
      o.access = access.normalized();
      // hung at the stand's top, on its corner toward the room
      const Vector2d hook = c + 0.15 * Vector2d(access.x() > 0 ? 1 : -1, access.y() > 0 ? 1 : -1);
      for (const char* t : {"window_wiper", "broom", "mug_brush"}) o.tools[t] = r3(Vector3d(hook.x(), hook.y(), 1.05));
      h.objects.push_back(o);
      break;
    }
  }

  // ---- the kitchen: a table with a mug, free on the side the robot works from; a counter
  {
    const Room& r = kitchen;
    const double tw = 1.2, td = 0.8;
    for (int attempt = 0; attempt < 40; ++attempt) {
      const bool turned = rng.u() < 0.5;
      const double a = turned ? td : tw, b = turned ? tw : td;
      const double x0 = r2(rng.range(r.r.x0 + 0.3, std::max(r.r.x0 + 0.3, r.r.x1 - 0.3 - a)));
      const double y0 = r2(rng.range(r.r.y0 + 0.3, std::max(r.r.y0 + 0.3, r.r.y1 - 0.3 - b)));
      const Rect t{x0, y0, x0 + a, y0 + b};
      // the side of the table with the most floor before it: the mug is near that edge
      const double room_side[4] = {t.y0 - r.r.y0, r.r.y1 - t.y1, t.x0 - r.r.x0, r.r.x1 - t.x1};  // S N W E
      int best = 0;
      for (int k = 1; k < 4; ++k)
        if (room_side[k] > room_side[best]) best = k;
      if (room_side[best] < 1.5) continue;
      Rect work = t;  // where the robot stands to clean the mug
      if (best == 0) work = {t.x0, t.y0 - 1.4, t.x1, t.y0};
      if (best == 1) work = {t.x0, t.y1, t.x1, t.y1 + 1.4};
      if (best == 2) work = {t.x0 - 1.4, t.y0, t.x0, t.y1};
      if (best == 3) work = {t.x1, t.y0, t.x1 + 1.4, t.y1};
      if (!free(t, r.r, 0.1)) continue;
      bool clear = true;
      for (const Rect& p : placed) clear &= !work.overlaps(p, 0);
      if (!clear) continue;
      h.solids.push_back(box("dining_table", "furniture", t.x0, t.y0, t.x1, t.y1, 0, 0.75));
      placed.push_back(t);
      placed.push_back(work);
      const Vector2d mc = best == 0 ? Vector2d(0.5 * (t.x0 + t.x1) + r2(rng.range(-0.3, 0.3)), t.y0 + 0.2)
                        : best == 1 ? Vector2d(0.5 * (t.x0 + t.x1) + r2(rng.range(-0.3, 0.3)), t.y1 - 0.2)
                        : best == 2 ? Vector2d(t.x0 + 0.2, 0.5 * (t.y0 + t.y1) + r2(rng.range(-0.3, 0.3)))
                                    : Vector2d(t.x1 - 0.2, 0.5 * (t.y0 + t.y1) + r2(rng.range(-0.3, 0.3)));
      h.solids.push_back(box("kitchen_mug", "object", mc.x() - 0.04, mc.y() - 0.04, mc.x() + 0.04, mc.y() + 0.04, 0.75, 0.85));
      Object tab;
      tab.name = "dining_table";
      tab.cls = "table";
      tab.description = "the kitchen table";
      tab.position = r3(Vector3d(0.5 * (t.x0 + t.x1), 0.5 * (t.y0 + t.y1), 0.75));
      tab.size = Vector3d(a, b, 0.75);
      tab.solid = "dining_table";
      h.objects.push_back(tab);
      Object m;
      m.name = "kitchen_mug";
      m.cls = "mug";
      m.description = "a mug on the kitchen table";
      m.position = r3(Vector3d(mc.x(), mc.y(), 0.8));
      m.size = Vector3d(0.08, 0.08, 0.10);
      m.solid = "kitchen_mug";
      h.objects.push_back(m);
      break;
    }
  }

  // ---- furniture along the walls: each room gets a few pieces, the middle stays free
  struct Piece {
    const char* name;
    double w, d, z;
  };
  static const Piece pieces[] = {{"sofa", 2.0, 0.9, 0.8},  {"armchair", 0.8, 0.8, 0.8}, {"shelf", 1.2, 0.4, 1.8},
                                 {"plant", 0.4, 0.4, 1.2}, {"sideboard", 1.4, 0.5, 0.9}, {"bed", 2.0, 1.4, 0.5},
                                 {"counter", 2.0, 0.6, 0.9}};
  int piece_no = 0;
  for (const Room& r : rooms) {
    const int n = rng.irange(1, 3);
    double used = 0;
    for (int k = 0; k < n; ++k) {
      const Piece& p = pieces[rng.irange(0, 6)];
      if (std::string(p.name) == "bed" && &r == &living) continue;
      for (int attempt = 0; attempt < 20; ++attempt) {
        const int side = rng.irange(0, 3);  // against the S, N, W or E wall
        const bool along_x = side < 2;
        const double a = along_x ? p.w : p.d, b = along_x ? p.d : p.w;
        double x0, y0;
        if (along_x) {
          x0 = r2(rng.range(r.r.x0 + 0.05, std::max(r.r.x0 + 0.05, r.r.x1 - 0.05 - a)));
          y0 = side == 0 ? r.r.y0 + 0.05 : r.r.y1 - 0.05 - b;
        } else {
          y0 = r2(rng.range(r.r.y0 + 0.05, std::max(r.r.y0 + 0.05, r.r.y1 - 0.05 - b)));
          x0 = side == 2 ? r.r.x0 + 0.05 : r.r.x1 - 0.05 - a;
        }
        const Rect f{x0, y0, x0 + a, y0 + b};
        if (used + f.area() > 0.25 * r.r.area() || !free(f, r.r, 0.3)) continue;
        h.solids.push_back(box(std::string(p.name) + "_" + std::to_string(++piece_no), "furniture", f.x0, f.y0, f.x1, f.y1, 0, p.z));
        placed.push_back(f);
        used += f.area();
        break;
      }
    }
  }
  // a low coffee table in the living room, free-standing (the broom goes round it)
  for (int attempt = 0; attempt < 20; ++attempt) {
    const Rect& R = living.r;
    const double x0 = r2(rng.range(R.x0 + 1.2, std::max(R.x0 + 1.2, R.x1 - 2.2))), y0 = r2(rng.range(R.y0 + 1.2, std::max(R.y0 + 1.2, R.y1 - 1.8)));
    const Rect f{x0, y0, x0 + 1.0, y0 + 0.6};
    if (!free(f, R, 1.0)) continue;
    h.solids.push_back(box("low_table", "furniture", f.x0, f.y0, f.x1, f.y1, 0, 0.45));
    placed.push_back(f);
    break;
  }

  // ---- the floor to sweep: the living room's, inside its walls
  {
    Object f;
    f.name = "living_room_floor";
    f.cls = "floor";
    f.description = "the floor of the living room";
    f.position = r3(Vector3d(0.5 * (living.r.x0 + living.r.x1), 0.5 * (living.r.y0 + living.r.y1), 0));
    f.size = r3(Vector3d(living.r.w() - 0.2, living.r.d() - 0.2, 0));
    h.objects.push_back(f);
  }
  // ---- the dock: the free spot of the living room nearest its middle
  {
    const Rect& R = living.r;
    Vector2d best(0.5 * (R.x0 + R.x1), 0.5 * (R.y0 + R.y1));
    double best_d = INFINITY;
    for (double x = R.x0 + 0.8; x <= R.x1 - 0.8; x += 0.1)
      for (double y = R.y0 + 0.8; y <= R.y1 - 0.8; y += 0.1) {
        const Rect f{x - 0.75, y - 0.75, x + 0.75, y + 0.75};
        bool ok = true;
        for (const Rect& p : placed) ok &= !f.overlaps(p, 0);
        const double d = std::hypot(x - 0.5 * (R.x0 + R.x1), y - 0.5 * (R.y0 + R.y1));
        if (ok && d < best_d) best_d = d, best = Vector2d(r2(x), r2(y));
      }
    h.dock = Vector3d(best.x(), best.y(), 0);
  }
  char size[64];
  std::snprintf(size, sizeof size, "%.1f m x %.1f m", W, D);
  std::string desc = std::to_string(static_cast<int>(rooms.size())) + " rooms in " + size + " (generated, seed " + std::to_string(opt.seed) + "): ";
  for (size_t k = 0; k < rooms.size(); ++k) desc += (k ? ", " : "") + rooms[k].name;
  h.description = desc;
  h.digest = "";
  return parseHome(toJson(h), h.name);  // validated, with its digest
}

}  // namespace chore::home
