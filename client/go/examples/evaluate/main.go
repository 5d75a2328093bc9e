// Command evaluate is a runnable example of the Go client: it stores a
// one-joint limit set, evaluates three rotations, streams a few batches with
// a bounded window, and deletes the set.
//
//	go run ./examples/evaluate -addr 127.0.0.1:50051
package main

import (
	"context"
	"flag"
	"fmt"
	"log"
	"math"
	"time"

	"github.com/jointlimits/jointlimits/client/go/jointlimits"
	pb "github.com/jointlimits/jointlimits/client/go/jointlimitsv1"
)

func main() {
	addr := flag.String("addr", "127.0.0.1:50051", "jointlimits-server address")
	flag.Parse()

	ctx, cancel := context.WithTimeout(context.Background(), 30*time.Second)
	defer cancel()
	c, err := jointlimits.Dial(*addr)
	if err != nil {
		log.Fatal(err)
	}
	defer c.Close()

	// The README's elbow: an ellipse of 10 x 145 degrees and a twist range.
	set, err := jointlimits.ParseLimitSetJSON([]byte(`{"name": "example_elbow",
		"joints": [{"joint": "r_elbow",
			"ellipse": {"halfAngleXDeg": 10, "halfAngleYDeg": 145},
			"twist": {"minDeg": -80, "maxDeg": 90}}]}`))
	if err != nil {
		log.Fatal(err)
	}
	stored, err := c.Put(ctx, set, 0)
	if err != nil {
		log.Fatal(err) // e.g. "jointlimits: PutLimitSet: Unavailable: ..." (jointlimits.Code(err) == codes.Unavailable)
	}
	fmt.Printf("stored %s version %d\n", stored.GetName(), stored.GetVersion())

	// Identity; 90 degrees about x (inside the 145-degree half angle toward
	// y); 90 degrees about y (swings +z toward +x: 80 degrees past 10).
	h := float32(math.Sqrt(0.5))
	rotations := []float32{0, 0, 0, 1, h, 0, 0, h, 0, h, 0, h}
	r, err := c.EvaluateRotations(ctx, "example_elbow", 3, rotations,
		jointlimits.EvaluateOptions{Clamp: true, ReportExcess: true})
	if err != nil {
		log.Fatal(err)
	}
	for i := 0; i < 3; i++ {
		fmt.Printf("frame %d: status %d, swing excess %.3f deg, clamped %v\n",
			i, r.GetStatus()[i], r.GetSwingExcessDeg()[i], r.GetRotations()[4*i:4*i+4])
	}

	// 16 batches over one stream, at most 4 in flight; results in order.
	batches := make([]*pb.FrameBatch, 16)
	for i := range batches {
		batches[i] = jointlimits.NewBatch("example_elbow", 3, rotations, jointlimits.EvaluateOptions{})
	}
	violating := 0
	err = c.EvaluateStream(ctx, batches, 4, func(r *pb.FrameResult) error {
		if err := jointlimits.BatchError(r); err != nil {
			return err
		}
		violating += int(r.GetViolatingFrames())
		return nil
	})
	if err != nil {
		log.Fatal(err)
	}
	fmt.Printf("streamed %d batches: %d violating frames\n", len(batches), violating)

	if _, err := c.Delete(ctx, "example_elbow", 0); err != nil {
		log.Fatal(err)
	}
}
