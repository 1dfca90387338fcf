"""The analysis of recorded bags, for `velkin analyze` (velkin_nodes.commands.analyze) and for any Python caller."""
