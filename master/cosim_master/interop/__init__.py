"""Other engines: SSP and OSP files of a scenario, running them in libcosim, ecos and
OMSimulator, and an FMU's variables as Markdown tables."""
