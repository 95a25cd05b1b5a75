"""Two hosts on one Linux machine: network namespaces joined by a veth pair (for the two-host
test and benchmark), and what crossed between them (sequence gaps in a recording)."""
