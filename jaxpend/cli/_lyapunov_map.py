"""placeholder"""
def add_parser(subparsers):
    subparsers.add_parser("lyapunov-map")
