"""Joint names in the paper's order (section 4.1: f1 peduncle ... f4 left pectoral fin)."""

JOINT_NAMES = ("peduncle", "caudal", "pectoral_right", "pectoral_left")
NUM_JOINTS = len(JOINT_NAMES)
