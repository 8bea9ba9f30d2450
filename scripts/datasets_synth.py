from octotune.workflow import job_log, synth_job

with job_log(snakemake.log[0]):
    synth_job(snakemake.output[0], snakemake.params.synth)
