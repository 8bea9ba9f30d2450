from octotune.workflow import job_log, summary_job

with job_log(snakemake.log[0]):
    summary_job(snakemake.input, snakemake.output, snakemake.params.run_info)
