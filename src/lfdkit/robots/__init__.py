"""Robot models: D-H chains with forward kinematics, geometric Jacobians and their derivatives; simulated arms and a humanoid."""

from lfdkit.robots.chains import ReducedChain, chain_from_table, get_robot, icub_arm, reduce_chain
from lfdkit.robots.derivatives import ChainKinematics, chain_kinematics, jacobian_ddot, jacobian_derivatives, jacobian_dot
from lfdkit.robots.dh import WAM_DH_TABLE, DHChain, wam

__all__ = [
    "DHChain", "wam", "WAM_DH_TABLE",
    # chains, derivatives (the MuJoCo arms are lfdkit.robots.arm, the humanoid lfdkit.robots.humanoid,
    # the compiled single-configuration kernels lfdkit.robots.kernels; imported on demand)
    "ReducedChain", "chain_from_table", "get_robot", "icub_arm", "reduce_chain",
    "ChainKinematics", "chain_kinematics", "jacobian_dot", "jacobian_ddot", "jacobian_derivatives",
]
