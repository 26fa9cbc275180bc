"""`generate`: a room, a seat and two sentences -> one whole-body motion in the room (`run`), with
its scene checked before any model loads (`scene`), its outputs (`outputs`), and `generate-batch`
over the rows of a table (`batch`)."""
