from octotune.workflow import job_log, pictures_job

with job_log(snakemake.log[0]):
    pictures_job(snakemake.input, snakemake.output, snakemake.params.point_cloud, snakemake.params.mapping)
