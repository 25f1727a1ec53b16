// What a split looks like on screen, as data: a port of revi.render.view's split_view
// (who draws what, whose shadows the client casts, whether a map goes with the video).
// The stage (stage.js) composes by it, as revi.render.view.SplitView.compose does.

/** Who casts shadows on a side that draws `drawn` and has the poses of `posed` too. */
function shadowCasters(ids, dynamic, drawn, posed, staticShadows) {
  const isStatic = ids.filter((a) => !dynamic.has(a));
  const needed = staticShadows || isStatic.some((a) => drawn.includes(a));
  const known = new Set([...drawn, ...posed, ...(needed ? isStatic : [])]);
  return ids.filter((a) => known.has(a));
}

/** The view of the split `client` / `server` (revi.render.view.split_view). */
export function splitView(ids, background, dynamic, client, server, codedMask, staticShadows) {
  const both = client.filter((a) => server.includes(a));
  if (both.length) throw new Error(`assets on both sides: ${both}`);
  const posed = server.filter((a) => client.length && dynamic.has(a));
  const backgroundOnClient = client.some((a) => background.has(a));
  const exactMask = !codedMask;
  return {
    client,
    server,
    posed,
    casters: shadowCasters(ids, dynamic, client, posed, staticShadows),
    backgroundOnClient,
    exactMask,
    masked: client.length > 0 && server.length > 0 && (exactMask || backgroundOnClient),
  };
}
