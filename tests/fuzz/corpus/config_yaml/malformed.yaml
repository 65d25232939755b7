robot:
  geometry: {r_a: [1, 2
  l_a: :
