// The relief slider's top. On a sphere: the exaggeration at which the largest value lifts (or
// sinks) the surface by 15 % of the radius, rounded up to 1, 2 or 5 × 10^k and never below 100.
// ETOPO5's 10.4 km trench gets ×100 (wanted ×92), as the slider always had; EGM96's 107 m low gets
// ×10,000 (wanted ×8,900): the "potato" of geoid pictures, which ×100 (0.2 % of the radius) could
// not show. Elsewhere (a plane, or no values) 100.
export const DEFAULT_RELIEF_MAX = 100;

export function reliefMaximum({ sphere, extreme, liftPerUnit }) {
  if (!sphere || !(extreme > 0) || !(liftPerUnit > 0)) return DEFAULT_RELIEF_MAX;
  const want = 0.15 / (extreme * liftPerUnit);
  if (!Number.isFinite(want)) return DEFAULT_RELIEF_MAX;
  const decade = 10 ** Math.floor(Math.log10(want));
  const nice = [1, 2, 5, 10].map((k) => k * decade).find((x) => x >= want * (1 - 1e-12));
  return Math.max(DEFAULT_RELIEF_MAX, nice);
}
