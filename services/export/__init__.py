"""``surrogate export``: a recording's data in the formats of other fields' tools."""
