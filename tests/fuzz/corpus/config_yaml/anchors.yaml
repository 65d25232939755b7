robot: &r
  geometry: &g {r_a: 1}
  inertia: *g
model: *r
bus: [*g, *r]
