"""Shared motion core: skeleton, HumanML3D representation, mirroring, formats, body proxy, synthesis."""
