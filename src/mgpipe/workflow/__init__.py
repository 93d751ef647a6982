"""What the Snakemake workflow decides before any job: config types, datasets, studies.

Plain functions that raise :class:`mgpipe.core.errors.InputError`, so they are tested without
Snakemake; ``workflow/rules/common.smk`` turns those errors into one-line ``WorkflowError``\\ s.
"""
