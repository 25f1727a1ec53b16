"""The measurement core: how every stage that measures (the server's probe, the
profiler, the estimators' training clips) renders a set of assets over frames, times it,
prices it in kbps, and forms and scores the composite of a split.

Bitrate from bytes is `revi.codec.bitrate`, the order of assets and the mode names are
`revi.control.split`, interval distances and screen boxes are `revi.scene.state`; this
stage puts them together with the renderer and the encoder."""
