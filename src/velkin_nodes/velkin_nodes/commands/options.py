"""The options that several subcommands share. Plain argparse: a command's parser imports this, and the help it
prints loads neither numpy nor the compiled core (the parsing of the values is velkin_nodes.commands.common)."""


def add_robot_options(p, required=True, otherwise=""):
    """--robot SPEC [--base LINK] [--tip LINK]; ``otherwise``: what the help says happens without --robot."""
    p.add_argument(
        "--robot",
        required=required,
        metavar="SPEC",
        help="built-in name (e.g. ur5e, panda, planar2r), a .urdf file or a DH .yaml file" + otherwise,
    )
    p.add_argument("--base", metavar="LINK", help="first link of the chain (default: the model's base / URDF root)")
    p.add_argument("--tip", metavar="LINK", help="last link of the chain (default: the model's tool / the URDF's single leaf)")


def add_q_option(p):
    """--q Q: the configuration, in chain order."""
    p.add_argument("--q", required=True, metavar="Q", help="comma-separated joint values in chain order (rad, m), e.g. -0.5,1.2,0.3")
