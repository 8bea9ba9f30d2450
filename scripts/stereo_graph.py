from octotune.workflow import job_log, stereo_graph_job

with job_log(snakemake.log[0]):
    stereo_graph_job(snakemake.input.dataset, snakemake.input.keyframes, snakemake.params.cloud_set,
                     snakemake.params.point_cloud, snakemake.output[0])
