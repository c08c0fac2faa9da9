// The metadata's error curve ([{vertices, relative_l2}], log-spaced from m to n): the error at any
// vertex count (interpolated in log-log, as the curve is a power law between its points) and the
// vertex count for a target error, by the server's rule (LodDataset::vertices_for_error: the
// smallest curve point at or under the target, n when none is) so client and server agree.
export function errorAt(curve, vertices) {
  if (!curve?.length) return null;
  const pts = [...curve].sort((a, b) => a.vertices - b.vertices);
  if (vertices <= pts[0].vertices) return pts[0].relative_l2;
  for (let i = 1; i < pts.length; ++i) {
    const a = pts[i - 1], b = pts[i];
    if (vertices <= b.vertices) {
      if (a.relative_l2 <= 0 || b.relative_l2 <= 0) return b.relative_l2;
      const s = Math.log(vertices / a.vertices) / Math.log(b.vertices / a.vertices);
      return Math.exp(Math.log(a.relative_l2) + s * (Math.log(b.relative_l2) - Math.log(a.relative_l2)));
    }
  }
  return pts[pts.length - 1].relative_l2;
}

export function verticesForError(curve, error, m, n) {
  let best = n;
  for (const p of curve ?? []) if (p.relative_l2 <= error && p.vertices < best && p.vertices >= m) best = p.vertices;
  return best;
}
