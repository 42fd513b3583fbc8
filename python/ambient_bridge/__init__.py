"""Python halves of ambient's OMPL and Drake bridges.

The Rust binary compiles these modules in and runs them in its embedded interpreter;
they are importable here too, for reading or debugging them on their own.
"""
