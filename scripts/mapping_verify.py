from octotune.workflow import job_log, verify_job

with job_log(snakemake.log[0]):
    verify_job(snakemake.input.graph, snakemake.input.trace, snakemake.params.settings, snakemake.params.mapping,
               snakemake.output[0], snakemake.resources.tmpdir)
