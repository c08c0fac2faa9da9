# One line per data set: the file stem (= the id the server serves) and the `lodglobe build` flags.
# Line i is built by the Job's completion index i, so the Job's completions must equal the line
# count (job-build.yaml), and the servers' init container waits for every id listed here.
apiVersion: v1
kind: ConfigMap
metadata:
  name: lodglobe-datasets
data:
  datasets.txt: |
    etopo5-l8 --grid /usr/share/ferret-vis/data/etopo5.cdf:ROSE --icosphere 8 --keep-isovalue 0 --locks tiered --unlock-below 2x --base-vertices 4000 --cost l2 --cost-refresh lazy --k 1
    sst-coads-jul-l6 --grid /usr/share/ferret-vis/data/coads_climatology.cdf:SST:6 --icosphere 6 --base-vertices 500 --max-error 0.01 --cost l2 --cost-refresh lazy --k 1
    geoid-egm96-l7 --grid /usr/share/proj/egm96_15.gtx --icosphere 7 --base-vertices 500 --max-error 0.01 --cost l2 --cost-refresh lazy --k 1
