"""Team communication: the binary team message, the seeded radio, send policies and `TeamChannel`.

See teamcomm/README.md for the message layout, the radio settings and the `--netem` file format.
"""
