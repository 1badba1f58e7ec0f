"""Input and output: result folders and XDMF, pictures, the scenes' command line and run wrapper."""
