"""Streaming: the manifest, the wire protocol, the REVI server and client (the paper's
Sections 3 and 6, Fig. 2)."""
