"""minio-init's stand-in on the smoke stack's moto S3 server: wait for the endpoint, create the
bucket with the app's keys (moto accepts any keys; there is no user or policy to make)."""

import os
import sys
import time

import boto3
from botocore.exceptions import BotoCoreError, ClientError

endpoint = os.environ.get("S3_ENDPOINT", sys.argv[1] if len(sys.argv) > 1 else "http://minio:9000")
bucket = os.environ["BUCKET"]
s3 = boto3.client("s3", endpoint_url=endpoint, region_name="us-east-1",
                  aws_access_key_id=os.environ["APP_ACCESS_KEY"], aws_secret_access_key=os.environ["APP_SECRET_KEY"])
deadline = time.monotonic() + 60
while True:
    try:
        s3.create_bucket(Bucket=bucket)
        break
    except ClientError as exc:
        if exc.response["Error"]["Code"] in ("BucketAlreadyOwnedByYou", "BucketAlreadyExists"):
            break
        raise
    except BotoCoreError as exc:
        if time.monotonic() > deadline:
            sys.exit(f"s3-init: {endpoint} did not answer within 60 s: {exc}")
        time.sleep(1)
print(f"s3-init: bucket {bucket} ready on {endpoint}")
